//! Records which pcdp-policy is compiled in: the tree's commit and a hash of the crate's
//! uncommitted changes (none: "clean") at build time, for the report's `pcdp_policy_build`.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::process::Command;

fn git(args: &[&str]) -> String {
    Command::new("git")
        .args(args)
        .current_dir("../..")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn main() {
    println!("cargo:rerun-if-changed=../../crates/pcdp-policy");
    println!("cargo:rerun-if-changed=../../.git/HEAD");
    let commit = git(&["rev-parse", "--short", "HEAD"]);
    let diff = git(&["diff", "HEAD", "--", "crates/pcdp-policy"]);
    let untracked = git(&[
        "ls-files",
        "--others",
        "--exclude-standard",
        "--",
        "crates/pcdp-policy",
    ]);
    let changes = if diff.is_empty() && untracked.is_empty() {
        "clean".to_string()
    } else {
        let mut h = DefaultHasher::new();
        (diff, untracked).hash(&mut h);
        format!("uncommitted changes {:016x}", h.finish())
    };
    println!("cargo:rustc-env=PCDP_POLICY_COMMIT={commit}");
    println!("cargo:rustc-env=PCDP_POLICY_CHANGES={changes}");
}
