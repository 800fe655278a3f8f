//! Build script: records the git commit (when built from a checkout) for job provenance,
//! and re-runs when the embedded migrations change or the checkout moves to another
//! commit (HEAD, the branch it names, or the packed refs change).
use std::path::Path;
use std::process::Command;

/// The trimmed standard output of `git ARGS`, if it succeeds.
fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    println!("cargo:rerun-if-changed=migrations");
    // A commit moves the branch, not HEAD (which names the branch): watch both, in
    // this checkout's git dir (a worktree has its own) and the common one.
    if let (Some(dir), Some(common)) = (
        git(&["rev-parse", "--git-dir"]),
        git(&["rev-parse", "--git-common-dir"]),
    ) {
        let mut watch = vec![
            Path::new(&dir).join("HEAD"),
            Path::new(&common).join("packed-refs"),
        ];
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watch.push(Path::new(&common).join(branch));
        }
        for p in watch {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_default();
    println!("cargo:rustc-env=SHATTER_GIT_COMMIT={commit}");
}
