//! The planner classes of a run: the paper's eight demonstrator classes (ids 0..8, see
//! [`PLANNER_CLASSES`]), then a user's own planners (ids 8.. in the order given). The files
//! name the whole vocabulary in their metadata (`planner_classes`), so training reads the
//! classes from the data and a model conditions on the user's classes too.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::sync::Arc;

use pcdp_sim::planners::{Planner, planner_by_name};

use crate::DemoError;
use crate::mcap_scan::{Event, walk};
use crate::schema::{METADATA_NAME, PLANNER_CLASSES, class_id};

/// Makes a user planner for an episode seed, or says why it cannot.
pub type PlannerFactory = Arc<dyn Fn(u64) -> Result<Box<dyn Planner>, String> + Send + Sync>;

/// A user's planner class: its name in the data and how to make one.
#[derive(Clone)]
pub struct UserClass {
    /// The class name (not a built-in class name; no comma).
    pub name: String,
    /// Makes the planner of an episode.
    pub make: PlannerFactory,
}

/// The vocabulary of a run: the built-in classes, then the user's.
#[derive(Clone, Default)]
pub struct Classes {
    user: Vec<UserClass>,
}

impl fmt::Debug for Classes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl Classes {
    /// The built-in classes and `user` (ids from 8 on), checked: names unique, not built-in,
    /// without commas, at most 255 classes in all.
    pub fn with_user(user: Vec<UserClass>) -> Result<Self, DemoError> {
        for (k, c) in user.iter().enumerate() {
            let bad = if c.name.trim().is_empty() || c.name.contains(',') {
                Some("a class name must be non-empty and without commas")
            } else if class_id(&c.name).is_some() {
                Some("it is the name of a built-in class")
            } else if user[..k].iter().any(|o| o.name == c.name) {
                Some("it is named twice")
            } else {
                None
            };
            if let Some(why) = bad {
                return Err(DemoError::Config(format!(
                    "user planner class {:?}: {why}",
                    c.name
                )));
            }
        }
        if PLANNER_CLASSES.len() + user.len() > usize::from(u8::MAX) {
            return Err(DemoError::Config(format!(
                "{} user planner classes: at most {} fit the class id",
                user.len(),
                usize::from(u8::MAX) - PLANNER_CLASSES.len()
            )));
        }
        Ok(Self { user })
    }

    /// Every class name in id order.
    pub fn names(&self) -> Vec<&str> {
        let user = self.user.iter().map(|c| c.name.as_str());
        PLANNER_CLASSES.iter().copied().chain(user).collect()
    }

    /// The name of class `id` (`"?"` for an unknown id).
    pub fn name(&self, id: u8) -> &str {
        self.names().get(usize::from(id)).copied().unwrap_or("?")
    }

    /// The id of class `name`.
    pub fn id(&self, name: &str) -> Option<u8> {
        self.names()
            .iter()
            .position(|&n| n == name)
            .map(|i| i as u8)
    }

    /// The planner of class `id` for an episode seeded `seed`.
    pub fn planner(&self, id: u8, seed: u64) -> Result<Box<dyn Planner>, String> {
        let k = usize::from(id);
        match k.checked_sub(PLANNER_CLASSES.len()) {
            None => planner_by_name(PLANNER_CLASSES[k], seed).ok_or_else(|| {
                format!("planner class {} is not in this build", PLANNER_CLASSES[k])
            }),
            Some(u) => match self.user.get(u) {
                Some(c) => (c.make)(seed),
                None => Err(format!("no planner class has id {id}")),
            },
        }
    }

    /// Parses `all` (every class) or comma-separated class names into ids; unknown or
    /// repeated names are an error listing the classes.
    pub fn parse(&self, s: &str) -> Result<Vec<u8>, DemoError> {
        if s.trim() == "all" {
            return Ok((0..self.names().len() as u8).collect());
        }
        let mut ids: Vec<u8> = Vec::new();
        for n in s.split(',').map(str::trim) {
            let id = self.id(n).ok_or_else(|| {
                DemoError::Config(format!(
                    "unknown planner class {n:?}; classes: {}",
                    self.names().join(", ")
                ))
            })?;
            if ids.contains(&id) {
                return Err(DemoError::Config(format!(
                    "planner class {n} is named twice in {s:?}"
                )));
            }
            ids.push(id);
        }
        Ok(ids)
    }
}

/// The class vocabulary a file's metadata names (`planner_classes`), the built-in classes for
/// a file from before the key; an error (naming `file`) unless the built-in classes come first.
pub fn file_vocabulary(
    file: &Path,
    metadata: &BTreeMap<String, String>,
) -> Result<Vec<String>, DemoError> {
    let Some(list) = metadata.get("planner_classes") else {
        return Ok(PLANNER_CLASSES.iter().map(|s| s.to_string()).collect());
    };
    let names: Vec<String> = list.split(',').map(str::to_string).collect();
    if names.len() < PLANNER_CLASSES.len() || names[..PLANNER_CLASSES.len()] != PLANNER_CLASSES {
        return Err(DemoError::Malformed {
            path: file.into(),
            problem: format!(
                "planner_classes {list:?} does not start with this build's classes {}",
                PLANNER_CLASSES.join(",")
            ),
        });
    }
    Ok(names)
}

/// The class vocabulary that demonstration file `path` names, read from its first MiB (the
/// writer puts the metadata record right after the MCAP header), without reading the episodes.
pub fn read_file_vocabulary(path: &Path) -> Result<Vec<String>, DemoError> {
    let mut head = Vec::new();
    (File::open(path).map_err(|e| DemoError::io(path, e))?)
        .take(1 << 20)
        .read_to_end(&mut head)
        .map_err(|e| DemoError::io(path, e))?;
    let mut found = BTreeMap::new();
    let _ = walk(&head, |event| match event {
        Event::Metadata { name, metadata } if name == METADATA_NAME => {
            found = metadata;
            Err(())
        }
        _ => Ok(()),
    });
    file_vocabulary(path, &found)
}

/// The vocabulary of a set of files: the longest one they name, of which every other must be a
/// prefix (two files that gave one id to different user classes are an error naming both).
pub fn merge_vocabularies<'a>(
    files: impl IntoIterator<Item = (&'a Path, Vec<String>)>,
) -> Result<Vec<String>, DemoError> {
    let mut longest: Option<(&Path, Vec<String>)> = None;
    for (path, names) in files {
        if let Some((first, known)) = &longest {
            let n = names.len().min(known.len());
            if names[..n] != known[..n] {
                return Err(DemoError::Config(format!(
                    "{} and {} name different planner classes ({} against {}): keep the \
                     demonstrations of different planner sets in separate folders",
                    first.display(),
                    path.display(),
                    known.join(","),
                    names.join(",")
                )));
            }
            if names.len() <= known.len() {
                continue;
            }
        }
        longest = Some((path, names));
    }
    Ok(longest.map_or_else(
        || PLANNER_CLASSES.iter().map(|s| s.to_string()).collect(),
        |(_, names)| names,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nearest_as(name: &str) -> UserClass {
        UserClass {
            name: name.into(),
            make: Arc::new(|_| Ok(Box::new(pcdp_sim::planners::nearest::Nearest))),
        }
    }

    #[test]
    fn user_classes_follow_the_built_in_ones() {
        let c = Classes::with_user(vec![nearest_as("mine"), nearest_as("yours")]).unwrap();
        assert_eq!(c.names().len(), 10);
        assert_eq!(c.id("mine"), Some(8));
        assert_eq!(c.name(9), "yours");
        assert_eq!(c.name(10), "?");
        assert_eq!(c.parse("nearest,yours").unwrap(), vec![0, 9]);
        assert_eq!(c.parse("all").unwrap().len(), 10);
        assert!(c.planner(8, 0).is_ok() && c.planner(6, 0).is_ok());
        let Err(err) = c.planner(10, 0) else {
            panic!("class 10 does not exist")
        };
        assert!(err.contains("no planner class has id 10"), "{err}");
        let err = c.parse("nearest,theirs").unwrap_err().to_string();
        assert!(err.contains("\"theirs\"") && err.contains("yours"), "{err}");
    }

    #[test]
    fn bad_user_class_names_are_refused() {
        for (names, why) in [
            (vec!["tare"], "built-in"),
            (vec!["a,b"], "commas"),
            (vec!["x", "x"], "twice"),
            (vec![""], "non-empty"),
        ] {
            let user = names.into_iter().map(nearest_as).collect();
            let err = Classes::with_user(user).unwrap_err().to_string();
            assert!(err.contains(why), "{err}");
        }
    }

    #[test]
    fn a_file_vocabulary_must_start_with_the_built_in_classes() {
        let path = std::path::Path::new("d.mcap");
        let mut meta = std::collections::BTreeMap::new();
        assert_eq!(file_vocabulary(path, &meta).unwrap().len(), 8);
        meta.insert(
            "planner_classes".into(),
            format!("{},mine", PLANNER_CLASSES.join(",")),
        );
        assert_eq!(file_vocabulary(path, &meta).unwrap()[8], "mine");
        meta.insert("planner_classes".into(), "mine,nearest".into());
        let err = file_vocabulary(path, &meta).unwrap_err().to_string();
        assert!(
            err.contains("d.mcap") && err.contains("does not start"),
            "{err}"
        );
    }

    #[test]
    fn vocabularies_merge_when_one_extends_the_other() {
        let base: Vec<String> = PLANNER_CLASSES.iter().map(|s| s.to_string()).collect();
        let with = |x: &str| [base.clone(), vec![x.to_string()]].concat();
        let (a, b) = (Path::new("a.mcap"), Path::new("b.mcap"));
        let merged = merge_vocabularies([(a, base.clone()), (b, with("mine"))]).unwrap();
        assert_eq!(merged, with("mine"));
        assert_eq!(merge_vocabularies([]).unwrap(), base);
        let err = merge_vocabularies([(a, with("mine")), (b, with("yours"))])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("a.mcap and b.mcap") && err.contains("yours"),
            "{err}"
        );
    }
}
