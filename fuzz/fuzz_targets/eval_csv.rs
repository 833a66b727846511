//! The results CSV that `pcdp eval` / `pcdp-eval` resume from (`pcdp_eval::read_results`). The
//! first byte picks the agent count (1-4), whether the physics and recovery columns are
//! expected, and whether the identity columns (`spec`, `model_sha256`) are asked for (a file
//! with or without them reads either way).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn scratch() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = if std::path::Path::new("/dev/shm").is_dir() {
            "/dev/shm"
        } else {
            "/tmp"
        };
        let dir = PathBuf::from(base).join(format!("pcdp-fuzz-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, body)) = data.split_first() else {
        return;
    };
    let agents = 1 + (mode & 3) as usize;
    let columns = pcdp_eval::Columns {
        agents,
        physics: mode & 4 != 0,
        recovery: mode & 8 != 0,
        identity: mode & 16 == 0,
    };
    let path = scratch().join("results.csv");
    std::fs::write(&path, body).expect("write the input");
    let _ = pcdp_eval::read_results(&path, columns);
});
