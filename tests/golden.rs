//! Golden files: the summary table of a reference batch run, compared byte
//! for byte. A change that is meant to alter behaviour updates them with
//! `MAVSWARM_UPDATE_GOLDEN=1 cargo test --release --test golden` and
//! commits the new file with the change that explains it; any other
//! difference is a regression (or a broken determinism).

use std::path::Path;
use std::process::Command;

fn check(name: &str, args: &[&str]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("run mavswarm");
    assert!(
        out.status.success(),
        "mavswarm {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = root.join("tests/golden").join(name);
    if std::env::var_os("MAVSWARM_UPDATE_GOLDEN").is_some() {
        std::fs::write(&file, &out.stdout).expect("write the golden file");
        return;
    }
    let want = std::fs::read(&file).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (create it with MAVSWARM_UPDATE_GOLDEN=1)",
            file.display()
        )
    });
    assert!(
        out.stdout == want,
        "mavswarm {args:?} differs from {}:\n--- want\n{}\n--- got\n{}",
        file.display(),
        String::from_utf8_lossy(&want),
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn batch_gusts_four_runs_seed_1() {
    check(
        "batch_gusts_runs4_seed1.csv",
        &[
            "batch",
            "missions/batch_gusts.toml",
            "--runs",
            "4",
            "--seed",
            "1",
            "--jobs",
            "2",
        ],
    );
}
