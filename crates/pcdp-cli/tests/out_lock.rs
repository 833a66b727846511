//! One writer per output folder: while a lock holder runs, `pcdp demos` (same shard) and
//! `pcdp eval` into its folder fail at once, naming the folder and the holder's process id;
//! another shard of the same run may share the folder.

mod common;

use common::{pcdp, tiny_demos, tiny_eval};

use pcdp_run::out_lock::{LOCK_FILE, OutputLock};

#[test]
fn a_second_writer_is_refused_naming_the_folder_and_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let me = format!("process {}", std::process::id());
    let demos = |shard: &str| {
        let mut args = tiny_demos(d);
        args.extend(["--max-steps", "4", "--shard", shard]);
        pcdp(&args)
    };
    {
        let _held = OutputLock::acquire(dir.path(), ".pcdp-shard1of2.lock").unwrap();
        let (code, stderr) = demos("1/2");
        assert_eq!(code, Some(1), "{stderr}");
        assert!(stderr.contains(d) && stderr.contains(&me), "{stderr}");
        // Shard 2 of the same run writes beside it.
        let (code, stderr) = demos("2/2");
        assert_eq!(code, Some(0), "{stderr}");
    }
    let eval = || {
        let mut args = tiny_eval(d);
        args.extend(["--max-steps", "4"]);
        pcdp(&args)
    };
    let held = OutputLock::acquire(dir.path(), LOCK_FILE).unwrap();
    let (code, stderr) = eval();
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains(d) && stderr.contains(&me), "{stderr}");
    assert!(!dir.path().join("results.csv").exists());
    drop(held);
    let (code, stderr) = eval();
    assert_eq!(code, Some(0), "{stderr}");
}
