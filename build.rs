//! Records the git revision of the source tree at build time, so that a log names the revision
//! its binary was built from, whatever checkout or `GIT_DIR` is current when it runs.

fn main() {
    let revision = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .env_remove("GIT_DIR")
        .env_remove("GIT_WORK_TREE")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_hexdigit()))
        .unwrap_or_else(|| "unknown".into());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .env_remove("GIT_DIR")
        .env_remove("GIT_WORK_TREE")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .is_some_and(|o| !o.stdout.is_empty());
    let suffix = if dirty && revision != "unknown" {
        "-dirty"
    } else {
        ""
    };
    println!("cargo:rustc-env=FREEFLOAT_GIT_REVISION={revision}{suffix}");
    // Rebuilt when HEAD moves or the index changes (a commit, a checkout, a staged edit): the
    // files of the checkout's own git folder (a worktree's is not `.git/`).
    let git = |arg: &str| {
        std::process::Command::new("git")
            .args(["rev-parse", arg])
            .env_remove("GIT_DIR")
            .output()
            .ok()
            .filter(|o| o.status.success())
            .and_then(|o| String::from_utf8(o.stdout).ok())
            .map(|s| std::path::PathBuf::from(s.trim()))
    };
    let watched = [
        git("--git-dir").map(|d| d.join("HEAD")),
        git("--git-dir").map(|d| d.join("index")),
        git("--git-common-dir").map(|d| d.join("refs").join("heads")),
        git("--git-common-dir").map(|d| d.join("packed-refs")),
    ];
    for p in watched.into_iter().flatten().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    println!("cargo:rerun-if-changed=build.rs");
    // With the `mujoco` feature, the folder `scripts/mujoco.sh` links `libmujoco` from (the one
    // `mujoco-rs` links against) goes into the binaries as an rpath, so they run without
    // `LD_LIBRARY_PATH`.
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_some() {
        if let Some(dir) = std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") {
            let dir = std::path::PathBuf::from(dir);
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
        }
    }
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
}
