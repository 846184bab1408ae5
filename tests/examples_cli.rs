//! The standard examples run to the end, write their CSVs and figure, and report their claims as
//! holding (exit code 0); a bad output folder is exit code 2, not a panic.

use std::path::{Path, PathBuf};
use std::process::Command;

/// An example's binary, built by `cargo test` next to this test's.
fn example(name: &str) -> PathBuf {
    let mut p = std::env::current_exe().unwrap();
    p.pop();
    if p.ends_with("deps") {
        p.pop();
    }
    p.join("examples").join(name)
}

fn runs_and_writes(name: &str, files: &[&str]) {
    runs_and_writes_rows(name, files, 10_001);
}

/// [`runs_and_writes`] for an example whose first CSV has `rows` lines.
fn runs_and_writes_rows(name: &str, files: &[&str], rows: usize) {
    let dir = std::env::temp_dir().join(format!("{name}-cli-{}", std::process::id()));
    let out = Command::new(example(name))
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("the example is built by cargo test");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("holds") && !stdout.contains("FAILS"),
        "{stdout}"
    );
    for f in files {
        let path: &Path = &dir.join(f);
        let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        assert!(len > 1000, "{} missing or empty", path.display());
    }
    let csv = std::fs::read_to_string(dir.join(files[0])).unwrap();
    assert_eq!(csv.lines().count(), rows, "one row per sample");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cartpole_both_solvers() {
    runs_and_writes(
        "cartpole",
        &[
            "single_shooting.csv",
            "multiple_shooting.csv",
            "cartpole.png",
        ],
    );
}

#[test]
fn pendubot() {
    runs_and_writes("pendubot", &["pendubot.csv", "pendubot.png"]);
}

#[test]
fn hexacopter() {
    runs_and_writes("hexacopter", &["hexacopter.csv", "hexacopter.png"]);
}

#[test]
fn mobile_robot() {
    runs_and_writes(
        "mobile_robot",
        &[
            "mobile_robot.csv",
            "mobile_robot.png",
            "mobile_robot_path.png",
        ],
    );
}

/// The chain of 10 masses comes to rest after its push and no mass crosses the wall (the
/// example's claims), one row per 5 ms sample over 8 s.
#[test]
fn chain() {
    runs_and_writes_rows("chain", &["chain.csv", "chain.png"], 1_601);
}

#[test]
fn unwritable_output_folder_is_exit_code_2() {
    let blocker = std::env::temp_dir().join(format!("examples-cli-{}", std::process::id()));
    std::fs::write(&blocker, b"a file, not a folder").unwrap();
    for name in [
        "cartpole",
        "pendubot",
        "hexacopter",
        "mobile_robot",
        "chain",
    ] {
        let out = Command::new(example(name))
            .args(["--duration", "0.01", "--out"])
            .arg(blocker.join("sub"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains("cannot create"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    std::fs::remove_file(&blocker).unwrap();
}

/// A model file whose model declares signals is refused by name, with what to do: a file
/// cannot give the function that writes them.
#[test]
fn a_model_file_with_signals_is_refused_with_what_to_do() {
    let dir = std::env::temp_dir().join(format!("run-model-signals-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("tracker.toml");
    let model = r#"
model = """
#[ocp(states(p, v), inputs(a), signals(r), signal_fn = reference)]
#[ocp(dynamics(p = v, v = a), stage_cost = 0.5 * ((p - r).powi(2) + a.powi(2)))]
struct Tracker {}
"""
"#;
    std::fs::write(&file, model).unwrap();
    let out = Command::new(example("run_model"))
        .arg(&file)
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("the example is built by cargo test");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("declares signals (r)") && stderr.contains("Model::set_signals"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
