//! `mavswarm batch --record`: recordings byte-identical across job
//! counts, and a bad truth rate refused naming the file and the key.

use super::*;

#[test]
fn batch_record_with_2_jobs_and_1_job_writes_byte_identical_recordings() {
    let one = tree(&batch_record("batch-j1", &["--jobs", "1"]));
    let two = tree(&batch_record("batch-j2", &["--jobs", "2"]));
    let names: Vec<_> = one.iter().map(|(p, _)| p.clone()).collect();
    for want in [
        "summary.csv",
        "run-0000/events.jsonl",
        "run-0000/summary.json",
        "run-0000/vehicles.csv",
        "run-0000/truth-1.csv",
        "run-0002/truth-3.csv",
    ] {
        assert!(names.contains(&PathBuf::from(want)), "{want} in {names:?}");
    }
    assert_eq!(one.len(), two.len());
    for ((pa, a), (pb, b)) in one.iter().zip(&two) {
        assert_eq!(pa, pb);
        assert!(
            a == b,
            "{} differs between --jobs 1 and --jobs 2",
            pa.display()
        );
    }
    // The truth log of a run shows the scripted 5 m climb, at 50 Hz.
    let truth = String::from_utf8(
        one.iter()
            .find(|(p, _)| p == Path::new("run-0000/truth-1.csv"))
            .unwrap()
            .1
            .clone(),
    )
    .unwrap();
    let t = TruthTable::parse(&truth).unwrap();
    let d = t.numbers("pos_d_m");
    assert_eq!(d.len(), 20 * 50 + 1);
    assert!(d.iter().flatten().any(|z| *z < -4.5));
    // Recording does not change the batch's results, and
    // --record-summary-only writes the table alone.
    let only = tree(&batch_record("batch-only", &["--record-summary-only"]));
    assert_eq!(
        only.len(),
        1,
        "{:?}",
        only.iter().map(|(p, _)| p).collect::<Vec<_>>()
    );
    assert_eq!(
        only[0],
        one.iter()
            .find(|(p, _)| p == Path::new("summary.csv"))
            .unwrap()
            .clone()
    );
}

#[test]
fn a_bad_truth_rate_is_exit_2_naming_file_and_key() {
    let dir = temp_dir("bad-truth-rate");
    std::fs::create_dir_all(&dir).unwrap();
    for bad in ["0", "-5", "1e9", "300.0"] {
        let file = dir.join("s.toml");
        std::fs::write(
            &file,
            format!("[record]\ntruth_rate_hz = {bad}\n\n[[fleet]]\nparams = \"quad\"\n"),
        )
        .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_mavswarm"))
            .arg("validate")
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("s.toml") && err.contains("truth_rate_hz"),
            "{bad}: {err}"
        );
    }
}
