//! Stamps the git commit the trace crate is built from into `SWARMLAB_COMMIT` (the
//! `recording` metadata record of every trace says by what it was made): the output of
//! `git rev-parse HEAD` (the commit checked out when the crate was built; changes not
//! committed are not noted), or `unknown` when git or the repository is not there (a build
//! from a source archive).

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
    // or packed). `--git-path` finds them in a linked work tree too. Only files that are
    // there are watched: cargo takes a missing one as changed, and would run this and
    // rebuild the crate at every build. (Packing refs deletes the loose ref, which is
    // watched, so the change is still seen.)
    let mut watch = vec!["HEAD".to_string(), "packed-refs".to_string()];
    watch.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    for name in watch {
        if let Some(path) = git(&["rev-parse", "--git-path", &name]) {
            if std::path::Path::new(&path).exists() {
                println!("cargo:rerun-if-changed={path}");
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
