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

#[test]
fn one_scenario_writes_its_files_its_cross_check_and_its_claims_hold() {
    let dir = std::env::temp_dir().join(format!("haptic-cli-out-{}", std::process::id()));
    let out = Command::new(example())
        .args([
            "--quiet",
            "--scenarios",
            "active-safety-uncooperative",
            "--cross-check",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("cross-check") && stdout.contains("QP ["),
        "{stdout}"
    );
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
