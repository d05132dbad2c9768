//! `cruiser render STATE OUT.svg|OUT.png`: a picture of a configuration.

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cruiser");

#[test]
fn render_writes_svg_and_png() {
    let sc =
        cruiser::io::scenario::Scenario::load(Path::new("tests/tools_data/tiny.toml")).unwrap();
    let (sys, _) = cruiser::protocol::prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("state.csv");
    cruiser::io::state_file::write(&sys, &st).unwrap();
    for name in ["pic.svg", "pic.png"] {
        let out = dir.path().join(name);
        let o = Command::new(BIN)
            .arg("render")
            .arg(&st)
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        if name.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        } else {
            let text = String::from_utf8(bytes).unwrap();
            assert_eq!(text.matches("<circle").count(), sys.particles.len());
            assert!(text.contains("<polygon"));
        }
    }
    let o = Command::new(BIN)
        .arg("render")
        .arg(&st)
        .arg(dir.path().join("pic.gif"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains(".svg or .png"));
}

#[test]
fn png_onto_a_full_device_is_a_clear_error() {
    // A symlink to /dev/full: the PNG encoder's write fails with ENOSPC, which
    // must come back as an error naming the file (never a silent empty picture).
    let full = Path::new("/dev/full");
    if !full.exists() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("state.csv");
    let mut p = cruiser::model::particles::Particles::default();
    p.push(1, 1.0, 1.0, [0.0, 0.0], [0.0; 2]);
    let sys = cruiser::model::system::System {
        sim_box: cruiser::model::walls::SimBox::new(10.0),
        particles: p,
        cruiser: None,
        time: 0.0,
    };
    cruiser::io::state_file::write(&sys, &st).unwrap();
    let link = dir.path().join("pic.png");
    std::os::unix::fs::symlink(full, &link).unwrap();
    let o = Command::new(BIN)
        .arg("render")
        .arg(&st)
        .arg(&link)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("pic.png") && err.contains("No space"), "{err}");
    eprintln!("{err}");
}
