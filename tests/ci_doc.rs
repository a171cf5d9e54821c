//! The CI job in docs/ci.md runs as written: its rivernav commands are taken from the
//! document and executed against this build.

use std::process::Command;

#[test]
fn the_documented_ci_job_runs() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/ci.md")).unwrap();
    let begin = doc.find("# rivernav-ci-begin").expect("begin marker");
    let end = doc.find("# rivernav-ci-end").expect("end marker");
    let commands: Vec<&str> = doc[begin..end]
        .lines()
        .skip(1)
        .map(str::trim)
        .filter(|l| l.starts_with("rivernav "))
        .collect();
    assert!(commands.len() >= 2, "{commands:?}");
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("recordings")).unwrap();
    for command in &commands {
        let args: Vec<&str> = command.split_whitespace().skip(1).collect();
        let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
            .args(&args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "`{command}` failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for artifact in ["recordings/flight.rrd", "recordings/compare.rrd"] {
        let r = rivernav::inspect::Recording::read(&dir.path().join(artifact)).unwrap();
        assert!(r.has_blueprint && !r.flight_ids().is_empty());
    }
}
