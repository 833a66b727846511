//! Where a run's maps come from: a folder of PNG map files (`--maps DIR`) or generated maps
//! (`--generate N`), as `pcdp eval`, `pcdp demos` and the bindings take them.

use std::path::{Path, PathBuf};

/// The maps of a run.
#[derive(Clone, Debug, PartialEq)]
pub enum MapSource {
    /// The PNG map files of a folder ([`png_files`]), taken in string order of their names as
    /// DARE takes them (`1.png`, `10.png`, `100.png`, `11.png`, ...).
    Folder(PathBuf),
    /// `count` generated maps of side `size_m` metres; map `k` is generated from the run's
    /// first generator seed plus `k`.
    Generated {
        /// Number of maps.
        count: usize,
        /// Map side in metres.
        size_m: f64,
    },
}

/// The map files of `dir`: plain files whose extension is `png` in any case (`a.png`,
/// `B.PNG`), sorted by file name as strings. An entry named like a map that is no readable
/// plain file (a folder, a dangling link) or whose name is not UTF-8 is an error naming it:
/// skipped silently, it would change which maps `--first`/`--count` select, and two names not
/// in UTF-8 could read alike in the results.
pub fn png_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let bad = |path: &Path, why: &str| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{}: {why}; rename or remove it", path.display()),
        )
    };
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let is_png = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !is_png {
            continue;
        }
        if path.file_name().and_then(|n| n.to_str()).is_none() {
            return Err(bad(&path, "a map file name that is not UTF-8"));
        }
        if !path.is_file() {
            return Err(bad(&path, "named like a map but not a readable plain file"));
        }
        paths.push(path);
    }
    paths.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(paths)
}

/// The files at positions `first..first + count` of `paths` in numeric order of their names
/// (`1.png, 2.png, ..., 10.png`; names that are not numbers come after, by string), returned in
/// string order (DARE's episode order). For DARE's 4000 training maps, `(0, Some(3900))` keeps
/// `1.png ..= 3900.png` (the training set) and `(3900, Some(100))` keeps `3901.png ..=
/// 4000.png` (the validation set), whatever the files' string order.
///
/// ```
/// use std::path::PathBuf;
/// let files: Vec<PathBuf> = ["1.png", "10.png", "2.png", "3.png", "a.png"].map(PathBuf::from).into();
/// let pick = pcdp_map::source::numeric_range(files, 1, Some(3));
/// assert_eq!(pick, ["10.png", "2.png", "3.png"].map(PathBuf::from));
/// ```
pub fn numeric_range(mut paths: Vec<PathBuf>, first: usize, count: Option<usize>) -> Vec<PathBuf> {
    let name = |p: &PathBuf| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let number = |p: &PathBuf| png_stem(&name(p)).parse::<u64>().unwrap_or(u64::MAX);
    paths.sort_by(|a, b| {
        number(a)
            .cmp(&number(b))
            .then_with(|| name(a).cmp(&name(b)))
    });
    let mut picked: Vec<PathBuf> = paths
        .into_iter()
        .skip(first)
        .take(count.unwrap_or(usize::MAX))
        .collect();
    picked.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    picked
}

/// A map file's name without its `.png` extension (any case): `"12.PNG"` -> `"12"`.
///
/// ```
/// assert_eq!(pcdp_map::source::png_stem("12.PNG"), "12");
/// assert_eq!(pcdp_map::source::png_stem("a.png"), "a");
/// assert_eq!(pcdp_map::source::png_stem("b.jpg"), "b.jpg");
/// ```
pub fn png_stem(name: &str) -> &str {
    match name.len().checked_sub(4) {
        Some(i) if name.is_char_boundary(i) && name[i..].eq_ignore_ascii_case(".png") => &name[..i],
        _ => name,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_files_ignore_case_and_other_files_and_refuse_entries_named_like_maps() {
        let dir = std::env::temp_dir().join(format!("pcdp-map-source-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for name in ["10.png", "2.PNG", "1.png", "notes.txt", "x.pngx"] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        let names: Vec<String> = png_files(&dir)
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["1.png", "10.png", "2.PNG"]);
        std::fs::create_dir_all(dir.join("sub.png")).unwrap();
        let e = png_files(&dir).unwrap_err().to_string();
        assert!(
            e.contains("sub.png") && e.contains("not a readable plain file"),
            "{e}"
        );
        std::fs::remove_dir_all(dir.join("sub.png")).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            std::os::unix::fs::symlink(dir.join("gone"), dir.join("dangling.png")).unwrap();
            assert!(
                png_files(&dir)
                    .unwrap_err()
                    .to_string()
                    .contains("dangling.png")
            );
            std::fs::remove_file(dir.join("dangling.png")).unwrap();
            let raw = std::ffi::OsStr::from_bytes(b"\xff\xfe.png");
            std::fs::write(dir.join(raw), b"").unwrap();
            assert!(
                png_files(&dir)
                    .unwrap_err()
                    .to_string()
                    .contains("not UTF-8")
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
