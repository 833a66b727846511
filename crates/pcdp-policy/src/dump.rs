//! Stage dumps for the per-stage comparison with torch (`experiments/torch_bits/stages.py`):
//! built with the `stage-dump` feature and run with `PCDP_DUMP=dir`, every [`stage!`](crate::stage) point
//! appends its values to `dir/<name>.f32` (little-endian float32). Without the feature a
//! point compiles to nothing.

/// Appends `values` (`&[f32]`) to `<PCDP_DUMP>/<name>.f32`, `name` formatted like `format!`
/// (only with the `stage-dump` feature).
#[macro_export]
macro_rules! stage {
    ($values:expr, $($name:tt)+) => {
        #[cfg(feature = "stage-dump")]
        $crate::dump::append(&format!($($name)+), $values);
        // Without the feature: never called, so nothing is computed or written.
        #[cfg(not(feature = "stage-dump"))]
        let _ = || {
            let _ = (&$values, format!($($name)+));
        };
    };
}

/// Appends `values` to `<PCDP_DUMP>/<name>.f32` when `PCDP_DUMP` is set.
#[cfg(feature = "stage-dump")]
pub fn append(name: &str, values: &[f32]) {
    use std::io::Write;
    use std::sync::OnceLock;
    static DIR: OnceLock<Option<std::path::PathBuf>> = OnceLock::new();
    let Some(dir) = DIR.get_or_init(|| std::env::var_os("PCDP_DUMP").map(Into::into)) else {
        return;
    };
    let path = dir.join(format!("{name}.f32"));
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let written = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .and_then(|mut f| f.write_all(&bytes));
    if let Err(e) = written {
        panic!("stage dump {}: {e}", path.display());
    }
}
