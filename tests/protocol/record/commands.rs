//! `mavswarm plot` and `mavswarm summary` on recordings: PNG and SVG
//! sheets, a fleet of 200, a missing directory, the summary's rows.

use super::*;

#[test]
fn plot_writes_a_png_of_the_requested_size_and_an_svg_that_parses() {
    let dir = temp_dir("plot");
    record_flight(&dir, 12);
    let png_path = dir.join("sheet.png");
    let out = mavswarm(&[
        "plot".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        png_path.as_os_str(),
        "--width".as_ref(),
        "900".as_ref(),
        "--height".as_ref(),
        "700".as_ref(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).expect("decodes");
    assert_eq!((info.width, info.height), (900, 700));
    // Not a blank sheet: some pixels are neither white nor black (lines).
    assert!(
        buf.chunks(3).any(|p| p[0] != p[1] || p[1] != p[2]),
        "coloured lines drawn"
    );

    let svg_path = dir.join("sheet.svg");
    let out = mavswarm(&[
        "plot".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        svg_path.as_os_str(),
        "--vehicles".as_ref(),
        "2".as_ref(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    assert_eq!(doc.root_element().attribute("width"), Some("1600"));
    assert!(
        svg.contains("sysid 2") && !svg.contains("sysid 1"),
        "only vehicle 2"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_handles_a_fleet_of_200() {
    let dir = temp_dir("plot200");
    let mut config = RecordConfig::new(&dir, EPOCH_US);
    config.when_full = WhenFull::Block;
    let rec = Recorder::create(config).unwrap();
    let sink = rec.sink();
    for tick in 0..=50 {
        for sysid in 1..=200u8 {
            sink.truth(sysid, truth_row(sysid, f64::from(tick) * 0.2));
        }
    }
    rec.finish().unwrap();
    let png_path = dir.join("fleet.png");
    let out = mavswarm(&[
        "plot".as_ref(),
        dir.as_os_str(),
        "--out".as_ref(),
        png_path.as_os_str(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("fleet.png"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_and_summary_of_a_missing_directory_fail_naming_it() {
    let dir = temp_dir("missing");
    for cmd in ["plot", "summary"] {
        let out = mavswarm(&[cmd.as_ref(), dir.as_os_str()]);
        assert_eq!(out.status.code(), Some(1), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&*dir.to_string_lossy()), "{cmd}: {err}");
    }
}

#[test]
fn summary_prints_a_row_per_vehicle() {
    let dir = temp_dir("summary");
    record_flight(&dir, 3);
    let out = mavswarm(&["summary".as_ref(), dir.as_os_str()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with("2 vehicles, 3.0 s simulated, 0 records dropped"),
        "{text}"
    );
    assert!(lines[1].starts_with("sysid"), "{text}");
    // The run, the header, two vehicles, then the tracking per mode.
    assert_eq!(lines.len(), 7, "{text}");
    assert!(
        lines[3].contains("quad-2") && lines[3].contains("2/2 done"),
        "{text}"
    );
    assert!(lines[4].starts_with("tracking error by mode"), "{text}");
    assert!(lines[6].contains("2: guided 10.00 /"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}
