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
/// `B.PNG`), sorted by file name as strings.
pub fn png_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let is_png = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if is_png && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(paths)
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
    fn png_files_ignore_case_and_skip_folders_and_other_files() {
        let dir = std::env::temp_dir().join(format!("pcdp-map-source-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("sub.png")).unwrap();
        for name in ["10.png", "2.PNG", "1.png", "notes.txt", "x.pngx"] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        let names: Vec<String> = png_files(&dir)
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["1.png", "10.png", "2.PNG"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
