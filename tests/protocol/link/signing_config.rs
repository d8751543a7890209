//! `[link.signing]`: keys inline or from a file, and errors naming the key.

use mavswarm::link::signing::SigningKey;
use mavswarm::scenario::Scenario;
use std::path::Path;

const FLEET: &str = "[[fleet]]\nparams = \"quad\"\n";

fn parse(dir: &Path, link: &str) -> Result<Scenario, mavswarm::config::ConfigError> {
    Scenario::from_text(&dir.join("s.toml"), &format!("{FLEET}\n{link}"))
}

#[test]
fn inline_key_file_key_and_defaults() {
    let dir = std::env::temp_dir().join(format!("mavswarm-signing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hex = "0a".repeat(32);
    let s = parse(&dir, "").unwrap();
    assert_eq!(s.link.signing.key, None);
    assert!(s.link.security_warnings().is_empty());
    let s = parse(&dir, &format!("[link.signing]\nkey = \"{hex}\"\n")).unwrap();
    assert_eq!(s.link.signing.key, Some(SigningKey::new([10; 32])));
    assert!(s.link.signing.require, "require defaults to true");
    std::fs::write(dir.join("k.hex"), format!("{hex}\n")).unwrap();
    std::fs::write(dir.join("k.bin"), [7u8; 32]).unwrap();
    let s = parse(
        &dir,
        "[link.signing]\nkey_file = \"k.hex\"\nrequire = false\n",
    )
    .unwrap();
    assert_eq!(s.link.signing.key, Some(SigningKey::new([10; 32])));
    assert!(!s.link.signing.require);
    let s = parse(&dir, "[link.signing]\nkey_file = \"k.bin\"\n").unwrap();
    assert_eq!(s.link.signing.key, Some(SigningKey::new([7; 32])));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_keys_name_file_and_key() {
    let dir = Path::new("/nonexistent-mavswarm");
    let err = |link: &str| parse(dir, link).unwrap_err().to_string();
    let e = err("[link.signing]\nkey = \"abc\"\n");
    assert!(
        e.contains("s.toml") && e.contains("link.signing.key") && e.contains("64"),
        "{e}"
    );
    let e = err(&format!("[link.signing]\nkey = \"{}\"\n", "00".repeat(32)));
    assert!(
        e.contains("link.signing.key") && e.contains("all-zero"),
        "{e}"
    );
    let e = err("[link.signing]\nrequire = true\n");
    assert!(
        e.contains("link.signing.key") && e.contains("exactly one"),
        "{e}"
    );
    let e = err("[link.signing]\nkey_file = \"missing.key\"\n");
    assert!(
        e.contains("link.signing.key_file") && e.contains("missing.key"),
        "{e}"
    );
    let e = err("[link.signing]\nkeys = \"x\"\n");
    assert!(e.contains("keys"), "{e}");
}

#[test]
fn per_vehicle_overrides() {
    let dir = Path::new(".");
    let fleet = "[[fleet]]\nparams = \"quad\"\ncount = 2\n";
    let parse = |link: &str| Scenario::from_text(&dir.join("s.toml"), &format!("{fleet}\n{link}"));
    let (a, b) = ("11".repeat(32), "22".repeat(32));
    let s = parse(&format!(
        "[link.signing]\nkey = \"{a}\"\n[[link.signing.vehicle]]\nindex = 1\nkey = \"{b}\"\nrequire = false\n"
    ))
    .unwrap();
    assert_eq!(s.link.signing_for(0).key, Some(SigningKey::new([0x11; 32])));
    assert!(s.link.signing_for(0).require);
    assert_eq!(s.link.signing_for(1).key, Some(SigningKey::new([0x22; 32])));
    assert!(!s.link.signing_for(1).require);
    // Spawned vehicles (index past the scenario fleet) get the fleet's.
    assert_eq!(s.link.signing_for(7), s.link.signing);
    // Only one vehicle signed: no fleet key needed.
    let s = parse(&format!(
        "[link.signing]\n[[link.signing.vehicle]]\nindex = 0\nkey = \"{b}\"\n"
    ))
    .unwrap();
    assert_eq!(s.link.signing_for(1).key, None);
    assert!(s.link.signing_for(0).require);
    let err = |link: &str| parse(link).unwrap_err().to_string();
    let e = err(&format!(
        "[link.signing]\n[[link.signing.vehicle]]\nindex = 2\nkey = \"{b}\"\n"
    ));
    assert!(
        e.contains("link.signing.vehicle[0].index") && e.contains("below 2"),
        "{e}"
    );
    let e = err("[link.signing]\n[[link.signing.vehicle]]\nindex = 0\n");
    assert!(e.contains("link.signing.vehicle[0].key"), "{e}");
    let e = err(&format!(
        "[link.signing]\nkey = \"{a}\"\n[[link.signing.vehicle]]\nindex = 0\n[[link.signing.vehicle]]\nindex = 0\n"
    ));
    assert!(e.contains("link.signing.vehicle[1].index"), "{e}");
}

#[test]
fn an_open_bind_without_required_signing_warns() {
    let dir = Path::new(".");
    let open = "[link]\nbind = \"0.0.0.0\"\n";
    let s = parse(dir, open).unwrap();
    assert_eq!(s.link.security_warnings().len(), 1);
    let s = parse(
        dir,
        &format!("{open}[link.signing]\nkey = \"{}\"\n", "11".repeat(32)),
    )
    .unwrap();
    assert!(s.link.security_warnings().is_empty());
    let s = parse(
        dir,
        &format!(
            "{open}[link.signing]\nkey = \"{}\"\nrequire = false\n",
            "11".repeat(32)
        ),
    )
    .unwrap();
    assert_eq!(s.link.security_warnings().len(), 1);
}
