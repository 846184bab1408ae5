//! The flagship example's command line: a bad output folder is a clear message and exit code 2.

use std::path::PathBuf;
use std::process::Command;

/// The example's binary, built by `cargo test` next to this test's.
fn example() -> PathBuf {
    let mut p = std::env::current_exe().unwrap();
    p.pop();
    if p.ends_with("deps") {
        p.pop();
    }
    p.join("examples").join("haptic_steering")
}

#[test]
fn unwritable_output_folder_is_an_error_not_a_panic() {
    let blocker = std::env::temp_dir().join(format!("haptic-cli-{}", std::process::id()));
    std::fs::write(&blocker, b"a file, not a folder").unwrap();
    let out = Command::new(example())
        .args(["--quiet", "--scenarios", "autopilot-cooperative", "--out"])
        .arg(blocker.join("sub"))
        .output()
        .expect("the example is built by cargo test");
    std::fs::remove_file(&blocker).unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("cannot create"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// One scenario's files; and in all four modes, at every check time, the controller's solution
/// refined to F = 0 and the Clarabel QP of the same problem agree to 1e-6 (the example's claim,
/// which sets its exit code).
#[test]
fn the_modes_write_their_files_and_their_cross_checks_agree() {
    let dir = std::env::temp_dir().join(format!("haptic-cli-out-{}", std::process::id()));
    let out = Command::new(example())
        .args([
            "--quiet",
            "--scenarios",
            "autopilot-cooperative,autopilot-uncooperative,active-safety-cooperative,active-safety-uncooperative",
            "--cross-check",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    let agree = "[holds] cross-check: C/GMRES and the QP on the same problem agree to 1e-6 at all 9 check times";
    assert_eq!(stdout.matches(agree).count(), 4, "{stdout}");
    for f in [
        "active-safety-uncooperative.png",
        "active-safety-uncooperative-adaptive.csv",
        "active-safety-uncooperative-non-adaptive.csv",
        "active-safety-uncooperative-cross-check.png",
    ] {
        let meta = std::fs::metadata(dir.join(f)).unwrap();
        assert!(meta.len() > 1000, "{f} is too small");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
