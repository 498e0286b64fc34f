//! Stamps the git commit the trace crate is built from into `SWARMLAB_COMMIT` (the
//! `recording` metadata record of every trace says by what it was made): the output of
//! `git rev-parse HEAD` (the commit checked out when the crate was built; changes not
//! committed are not noted), or `unknown` when git or the repository is not there (a build
//! from a source archive).

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).filter(|c| !c.is_empty());
    let stamp = commit.unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=SWARMLAB_COMMIT={stamp}");
    // Run again when HEAD moves: a checkout changes HEAD, a commit the branch's ref (loose,
    // or packed). `--git-path` finds them in a linked work tree too. Only paths that are
    // there are watched: cargo takes a missing one as changed, and would run this and
    // rebuild the crate at every build. A branch whose ref is only packed gets its loose
    // ref at the next commit, so then the nearest folder of it that is there is watched
    // (cargo sees a new file under it; a branch `a/b` may have no `a/` either); packing
    // refs deletes the loose ref, so a missing `packed-refs` needs no watch.
    let watch = |path: &Path| println!("cargo:rerun-if-changed={}", path.display());
    for name in ["HEAD", "packed-refs"] {
        if let Some(path) = git(&["rev-parse", "--git-path", name]) {
            let path = Path::new(&path);
            if path.exists() {
                watch(path);
            }
        }
    }
    let branch = git(&["symbolic-ref", "-q", "HEAD"]);
    if let Some(path) = branch.and_then(|b| git(&["rev-parse", "--git-path", &b])) {
        if let Some(there) = Path::new(&path).ancestors().find(|p| p.exists()) {
            watch(there);
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
