//! Hostile input through the `sous` binary: for every kind of file (tree, setup, URDF, food, DMP,
//! WAV) and for the command-line flags, a table of inputs that must each end, within a time limit,
//! with exit code 2 (bad input, nothing moved) and a message that locates the problem (the file, or
//! the flag), never a panic, an abort or a hang.

use crate::support::{scratch, write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The longest any hostile input may take to be refused.
const LIMIT: Duration = Duration::from_secs(20);

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn project(rel: &str) -> String {
    root().join(rel).display().to_string()
}

/// Runs `sous args` from the project root, killing it at [`LIMIT`]; returns the exit code (None
/// for a signal) and stderr, and fails the test if it hangs.
fn sous(args: &[String]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sous"))
        .current_dir(root())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("sous {} did not end within {LIMIT:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status.code(), reader.join().unwrap())
}

/// Asserts that every case ends with exit code 2 and a message holding its expected text and its
/// location (a path or a flag name).
fn assert_refused(cases: &[(Vec<String>, &str, String)]) {
    for (args, says, at) in cases {
        let (code, err) = sous(args);
        let shown = format!("sous {}: exit {code:?}\n{err}", args.join(" "));
        assert_eq!(code, Some(2), "{shown}");
        assert!(!err.contains("panicked"), "{shown}");
        assert!(err.contains(says), "expected `{says}`: {shown}");
        assert!(
            err.contains(at.as_str()),
            "expected the location `{at}`: {shown}"
        );
    }
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// `robots/sim.ron` with absolute paths, with `from` replaced by `to` (each must be there), written
/// to `dir`.
fn setup_with(dir: &Path, changes: &[(&str, &str)]) -> PathBuf {
    let robots = root().join("robots");
    let mut text = std::fs::read_to_string(robots.join("sim.ron")).unwrap();
    let mut all = vec![
        (
            "urdf: \"panda.urdf\"".to_string(),
            format!("urdf: {:?}", robots.join("panda.urdf")),
        ),
        (
            "foods_dir: \"../foods\"".to_string(),
            format!("foods_dir: {:?}", root().join("foods")),
        ),
    ];
    all.extend(changes.iter().map(|(a, b)| (a.to_string(), b.to_string())));
    for (from, to) in all {
        assert!(text.contains(&from), "sim.ron holds `{from}`");
        text = text.replacen(&from, &to, 1);
    }
    write(dir, "sim.ron", &text)
}

#[test]
fn hostile_trees_exit_2_at_a_location() {
    let dir = scratch();
    let doubling: Vec<String> = std::iter::once(r#""p0": "xxxxxxxxxxxxxxxx""#.to_string())
        .chain((1..64).map(|i| format!(r#""p{i}": "$p{}$p{}""#, i - 1, i - 1)))
        .collect();
    let exp = format!("Tree(params: {{{}}}, root: Succeed)", doubling.join(", "));
    let many = format!(
        "Tree(root: Sequence([{}]))",
        vec!["Succeed"; 600_000].join(",")
    );
    let deep = format!(
        "Tree(root: {}Succeed{})",
        "Invert(".repeat(5000),
        ")".repeat(5000)
    );
    for i in 0..40 {
        write(
            &dir,
            &format!("inc{i}.ron"),
            &format!("Tree(include: [\"inc{}.ron\"])", i + 1),
        );
    }
    write(&dir, "inc40.ron", "Tree()");
    let huge = dir.join("huge.ron");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(sous_api::input::MAX_TEXT_BYTES + 1)
        .unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        ("exp.ron", exp, "longer than 65536 bytes"),
        ("many.ron", many, "more than 500000 values"),
        ("deep.ron", deep, "nesting deeper than 256"),
        ("nan.ron", "Tree(root: Wait(NaN))".into(), "finite"),
        (
            "long.ron",
            "Tree(root: Timeout(1e300, Succeed))".into(),
            "out of range",
        ),
        (
            "top.ron",
            "Tree(include: [\"inc0.ron\"], root: Succeed)".into(),
            "one include too many",
        ),
    ];
    let mut table = Vec::new();
    for (name, text, says) in &cases {
        let path = write(&dir, name, text);
        let p = path.display().to_string();
        // The include that is one too many is located where it is written.
        let at = match *name {
            "top.ron" => format!("{}:1:", dir.join("inc30.ron").display()),
            _ => format!("{p}:"),
        };
        table.push((strings(&["validate", &p]), *says, at));
    }
    let p = huge.display().to_string();
    table.push((strings(&["validate", &p]), "up to 16777216 bytes", p));
    assert_refused(&table);
}

#[test]
fn hostile_setup_files_exit_2_naming_the_field() {
    let tree = project("trees/touch.ron");
    let mut table = Vec::new();
    for (from, to, says) in [
        ("audio_rate: 44100.0,", "audio_rate: 1e10,", "audio_rate"),
        (
            "control_rate: 1000.0,",
            "control_rate: 1e-3,",
            "control_rate",
        ),
        (
            "contact_thresholds: (20.0,",
            "contact_thresholds: (NaN,",
            "wrench.contact_thresholds[0]",
        ),
        (
            "payload_error: (0.1, 0.5),",
            "payload_error: (NaN, 0.5),",
            "payload_error[0]",
        ),
        (
            "base: Pose(xyz: (0.55,",
            "base: Pose(xyz: (inf,",
            "base.xyz[0]",
        ),
        (
            "faults: [],",
            "faults: [WrenchStall(arm: \"knife\", start: NaN, duration: None)],",
            "faults[0].start",
        ),
        ("substeps: 10,", "substeps: 100000,", "substeps"),
    ] {
        let setup = setup_with(&scratch(), &[(from, to)]);
        let s = setup.display().to_string();
        for args in [
            vec!["validate", &tree, "--robot", &s],
            vec!["run", &tree, "--robot", &s, "--quiet"],
        ] {
            table.push((strings(&args), says, format!("{s}:")));
        }
    }
    assert_refused(&table);
}

#[test]
fn hostile_urdfs_exit_2_located_in_the_urdf() {
    let panda = std::fs::read_to_string(root().join("robots/panda.urdf")).unwrap();
    let dir = scratch();
    let mut table = Vec::new();
    let q = "--q=0,0,0,0,0,0,0".to_string();
    for (name, from, to, says) in [
        (
            "self.urdf",
            "<child link=\"panda_link2\"/>",
            "<child link=\"panda_link1\"/>",
            "both parent and child",
        ),
        (
            "cycle.urdf",
            "<parent link=\"panda_link0\"/>",
            "<parent link=\"panda_hand_tcp\"/>",
            "its joints form a cycle",
        ),
        (
            "nan.urdf",
            "<axis xyz=\"0 0 1\"/>",
            "<axis xyz=\"NaN 0 1\"/>",
            "zero or invalid axis",
        ),
        (
            "limits.urdf",
            "lower=\"-2.8973\" upper=\"2.8973\"",
            "lower=\"2.8973\" upper=\"-2.8973\"",
            "must not exceed upper",
        ),
    ] {
        assert!(panda.contains(from), "{from}");
        let path = write(&dir, name, &panda.replacen(from, to, 1));
        let p = path.display().to_string();
        table.push((
            vec!["fk".into(), p.clone(), q.clone()],
            says,
            format!("{p}:"),
        ));
    }
    // The same robot description behind a setup file: `validate` reads it too.
    let sub = scratch();
    std::fs::copy(dir.join("self.urdf"), sub.join("bad.urdf")).unwrap();
    let setup = setup_with(&sub, &[]);
    let text = std::fs::read_to_string(&setup).unwrap().replacen(
        &format!("urdf: {:?}", root().join("robots/panda.urdf")),
        "urdf: \"bad.urdf\"",
        1,
    );
    let setup = write(&sub, "sim.ron", &text);
    let bad = sub.join("bad.urdf").display().to_string();
    table.push((
        strings(&[
            "validate",
            &project("trees/cut.ron"),
            "--robot",
            &setup.display().to_string(),
        ]),
        "both parent and child",
        format!("{bad}:"),
    ));
    assert_refused(&table);
}

#[test]
fn hostile_food_files_exit_2_naming_the_field() {
    let cucumber = std::fs::read_to_string(root().join("foods/cucumber.ron")).unwrap();
    // Whatever value `sous tune` last wrote: `phi_x: <number>`.
    let phi_x = cucumber[cucumber.find("phi_x: ").unwrap()..]
        .split(',')
        .next()
        .unwrap()
        .to_string();
    let foods = scratch();
    let mut table = Vec::new();
    for (name, from, to, says) in [
        (
            "tiny",
            "diameter: (42, 35, 50)",
            "diameter: (0, 0, 0)",
            "shape.diameter",
        ),
        (
            "room",
            "length: (200, 180, 230)",
            "length: (5000, 4000, 6000)",
            "shape.length",
        ),
        (
            "nan",
            "density: (950, 940, 1100)",
            "density: (NaN, 940, 1100)",
            "material.density",
        ),
        ("phi", phi_x.as_str(), "phi_x: inf", "dmp.phi_x"),
    ] {
        assert!(cucumber.contains(from), "{from}");
        let text = cucumber
            .replacen("name: \"cucumber\"", &format!("name: \"{name}\""), 1)
            .replacen(from, to, 1);
        let path = write(&foods, &format!("{name}.ron"), &text);
        let p = path.display().to_string();
        // Read by the simulator (the food on the board) and by the slicing skill (`phi_from`).
        let setup = setup_with(
            &scratch(),
            &[(
                &format!("foods_dir: {:?}", root().join("foods")),
                &format!("foods_dir: {foods:?}"),
            )],
        );
        table.push((
            strings(&[
                "run",
                &project("trees/touch.ron"),
                "--robot",
                &setup.display().to_string(),
                "--food",
                name,
                "--quiet",
            ]),
            says,
            format!("{p}:"),
        ));
        table.push((
            strings(&[
                "validate",
                &project("trees/cut.ron"),
                "--set",
                &format!("phi_from={p}"),
            ]),
            says,
            p,
        ));
    }
    assert_refused(&table);
}

#[test]
fn hostile_dmp_files_exit_2_naming_the_field() {
    let stroke = std::fs::read_to_string(root().join("skills/slice_dmp/stroke.dmp.ron")).unwrap();
    let dir = scratch();
    let out = dir.join("out.csv").display().to_string();
    let tau = stroke
        .lines()
        .find(|l| l.trim_start().starts_with("tau:"))
        .unwrap()
        .to_string();
    let mut table = Vec::new();
    for (name, from, to, says) in [
        (
            "tau.dmp.ron",
            tau.as_str(),
            "    tau: 1e-300,",
            "tau must be",
        ),
        (
            "alpha.dmp.ron",
            "alpha: 25.0,",
            "alpha: NaN,",
            "alpha must be",
        ),
        ("eps.dmp.ron", "eps: 1e-8,", "eps: inf,", "eps"),
        ("format.dmp.ron", "format: 1,", "format: 99999999999,", ""),
    ] {
        assert!(stroke.contains(from), "{from}");
        let path = write(&dir, name, &stroke.replacen(from, to, 1));
        let p = path.display().to_string();
        table.push((
            strings(&["dmp", "rollout", &p, "--out", &out]),
            says,
            format!("{p}:"),
        ));
    }
    // Demonstrations: a stroke of a million seconds, positions of 1e300 m.
    for (name, text, says) in [
        (
            "slow.csv",
            (0..20)
                .map(|i| format!("{}.0,0,0,0\n", i * 100_000))
                .collect::<String>(),
            "a stroke lasts",
        ),
        (
            "far.csv",
            (0..20)
                .map(|i| format!("{}.0,1e300,0,0\n", i))
                .collect::<String>(),
            "farther than",
        ),
    ] {
        let path = write(&dir, name, &format!("t,x,y,z\n{text}"));
        let p = path.display().to_string();
        let fitted = dir.join("fit.dmp.ron").display().to_string();
        table.push((
            strings(&["dmp", "fit", &p, "--out", &fitted]),
            says,
            format!("{p}:"),
        ));
    }
    assert_refused(&table);
}

/// A 16-bit PCM WAV header at 44.1 kHz with the given channels, bits and stated data length.
fn wav_header(channels: u16, bits: u16, data_len: u32) -> Vec<u8> {
    let align = channels.wrapping_mul(bits / 8);
    let mut h = Vec::new();
    h.extend_from_slice(b"RIFF");
    h.extend_from_slice(&36u32.wrapping_add(data_len).to_le_bytes());
    h.extend_from_slice(b"WAVEfmt ");
    h.extend_from_slice(&16u32.to_le_bytes());
    h.extend_from_slice(&1u16.to_le_bytes());
    h.extend_from_slice(&channels.to_le_bytes());
    h.extend_from_slice(&44_100u32.to_le_bytes());
    h.extend_from_slice(&44_100u32.wrapping_mul(u32::from(align)).to_le_bytes());
    h.extend_from_slice(&align.to_le_bytes());
    h.extend_from_slice(&bits.to_le_bytes());
    h.extend_from_slice(b"data");
    h.extend_from_slice(&data_len.to_le_bytes());
    h
}

#[test]
fn hostile_wavs_exit_2_naming_the_file() {
    let dir = scratch();
    let mut table = Vec::new();
    let body = vec![0u8; 8820];
    for (name, header, says) in [
        ("channels.wav", wav_header(100, 16, 8800), "100 channels"),
        ("bits.wav", wav_header(1, 0, 8820), "WAV"),
        ("claims.wav", wav_header(1, 16, u32::MAX), "WAV"),
        ("zero.wav", wav_header(0, 16, 8820), "WAV"),
    ] {
        let mut bytes = header;
        bytes.extend_from_slice(&body);
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let p = path.display().to_string();
        table.push((strings(&["features", &p]), says, format!("{p}:")));
    }
    let huge = dir.join("huge.wav");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(sous_api::input::MAX_WAV_BYTES + 1)
        .unwrap();
    let p = huge.display().to_string();
    table.push((strings(&["features", &p]), "up to 67108864 bytes", p));
    assert_refused(&table);
}

#[test]
fn hostile_flags_exit_2_naming_the_flag() {
    let cut = project("trees/cut.ron");
    let dmp = project("skills/slice_dmp/stroke.dmp.ron");
    let demo = project("skills/slice_dmp/demos/demo_00.csv");
    let out = scratch().join("o").display().to_string();
    let wav = scratch().join("x.wav").display().to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["validate", &cut, "--thickness=-0.01"], "--thickness"),
        (
            vec!["validate", &cut, "--thickness", "1e300"],
            "--thickness",
        ),
        (vec!["run", &cut, "--thickness", "NaN"], "--thickness"),
        (vec!["validate", &cut, "--thickness", "0.4"], "--thickness"),
        (vec!["validate", &cut, "--slices", "0"], "--slices"),
        (vec!["run", &cut, "--food", "../../etc/passwd"], "--food"),
        (
            vec![
                "dmp",
                "rollout",
                &dmp,
                "--dt",
                "1e-300",
                "--strokes",
                "2",
                "--out",
                &out,
            ],
            "--dt",
        ),
        (
            vec![
                "dmp",
                "rollout",
                &dmp,
                "--strokes",
                "4294967295",
                "--out",
                &out,
            ],
            "--strokes",
        ),
        (
            vec!["dmp", "rollout", &dmp, "--phi-x", "1e300", "--out", &out],
            "--phi-x",
        ),
        (
            vec![
                "dmp",
                "fit",
                &demo,
                "--gaussians",
                "100000000",
                "--out",
                &out,
            ],
            "--gaussians",
        ),
        (
            vec!["dmp", "fit", &demo, "--lambda", "inf", "--out", &out],
            "--lambda",
        ),
        (
            vec!["dmp", "demo", "--out-dir", &out, "--count", "1000000000"],
            "--count",
        ),
        (vec!["bench", "tree", "--nodes", "0"], "--nodes"),
        (
            vec!["bench", "tree", "--ticks", "99999999999999"],
            "--ticks",
        ),
        (vec!["bench", "sim", "--thickness", "0"], "--thickness"),
        (vec!["bench", "sim", "--runs", "0"], "--runs"),
        (vec!["bench", "cutting", "--trials", "0"], "--trials"),
        (
            vec!["fk", "robots/panda.urdf", "--q", "0,0,0,NaN,0,0,0"],
            "--q",
        ),
        (vec!["features", &wav, "--window", "1e6"], "--window"),
        (vec!["features", &wav, "--hop", "0"], "--hop"),
    ];
    let table: Vec<_> = cases
        .into_iter()
        .map(|(args, flag)| (strings(&args), flag, flag.to_string()))
        .collect();
    assert_refused(&table);
}
