//! Stamps the build with the git revision it was made from (`SKYLOOP_GIT_REVISION`), for
//! the metadata of a recording; `unknown` outside a git checkout. It is the commit the
//! build started from: uncommitted changes are not flagged (a build script that re-ran on
//! every edit would rebuild the command at every edit).

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let revision = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=SKYLOOP_GIT_REVISION={revision}");
    // A new commit moves the branch's ref (or packed-refs); HEAD moves on a checkout.
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        if let Some(head) = git(&["symbolic-ref", "-q", "HEAD"]) {
            println!("cargo:rerun-if-changed={dir}/{head}");
        }
        println!("cargo:rerun-if-changed={dir}/packed-refs");
    }
}
