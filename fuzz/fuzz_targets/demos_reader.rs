//! The MCAP demonstration reader (`pcdp_demos::read_file_with`) and the training windows built
//! from what it returns. The first byte picks the file name (finished or `.partial`), the
//! decoding detail and the damage policy; the rest is the file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pcdp_demos::{Detail, Filter, OnDamage, build_windows, read_file_with};
use std::path::PathBuf;
use std::sync::OnceLock;

fn scratch() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = if std::path::Path::new("/dev/shm").is_dir() { "/dev/shm" } else { "/tmp" };
        let dir = PathBuf::from(base).join(format!("pcdp-fuzz-demos-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, body)) = data.split_first() else { return };
    let name = if mode & 1 == 0 { "shard1of1-part0000.mcap" } else { "shard1of1-part0000.mcap.partial" };
    let detail = if mode & 2 == 0 { Detail::Full } else { Detail::Actions };
    let on_damage = if mode & 4 == 0 { OnDamage::Fail } else { OnDamage::Skip };
    let path = scratch().join(name);
    std::fs::write(&path, body).expect("write the input");
    let mut episodes = Vec::new();
    if read_file_with(&path, detail, &Filter::default(), on_damage, |e| episodes.push(e)).is_ok()
        && detail == Detail::Full
    {
        let windows = build_windows(&episodes, true);
        let steps: usize = episodes.iter().map(|e| e.steps.len()).sum();
        assert!(windows.len() <= steps);
    }
});
