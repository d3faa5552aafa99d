//! The backend contract: determinism by seed, observation layout, ground truth, faults, setup and food
//! files with located errors.

mod common;

use common::{setup_path, sim};
use sous_api::{Backend, ContactState, Observation};
use sous_sim::scripted::{CutPlan, run_plan};
use sous_sim::{Fault, FaultStream, FoodLibrary, SimBackend, SimError, SimOptions, SimSetup};
use std::path::PathBuf;

fn record(seed: u64, seconds: f64) -> (Vec<u8>, Vec<u8>) {
    let mut s = sim("cucumber", seed, true);
    let mut audio = Vec::new();
    let mut wrench = Vec::new();
    run_plan(&mut s, CutPlan::default(), seconds, |_, obs| {
        for v in &obs.audio.samples {
            audio.extend_from_slice(&v.to_le_bytes());
        }
        for a in &obs.arms {
            for v in a
                .wrench
                .to_vector()
                .iter()
                .chain(std::iter::once(&a.wrench_t))
            {
                wrench.extend_from_slice(&v.to_le_bytes());
            }
        }
    })
    .expect("steps");
    (audio, wrench)
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let (a1, w1) = record(42, 5.0);
    let (a2, w2) = record(42, 5.0);
    let (a3, w3) = record(43, 5.0);
    assert!(
        a1.len() > 4 * 44100 * 4 * 4,
        "too little audio: {}",
        a1.len()
    );
    assert!(a1 == a2, "audio differs between runs of one seed");
    assert!(w1 == w2, "wrench differs between runs of one seed");
    assert!(a1 != a3 && w1 != w3, "another seed gives the same episode");
}

#[test]
fn observations_have_the_advertised_layout() {
    let mut s = sim("tomato", 1, true);
    let info = s.info().clone();
    assert_eq!(
        info.arms
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>(),
        ["knife", "tong"]
    );
    assert_eq!(info.mics.len(), 4);
    assert_eq!(info.audio_rate, 44100.0);
    assert_eq!(info.wrench_rate, 100.0);
    assert!(info.capabilities.ground_truth);
    let mut obs = Observation::default();
    let mut frames = 0usize;
    let mut wrench_updates = 0;
    let mut last_wt;
    let hold: Vec<_> = {
        s.observe(&mut obs).expect("observe");
        obs.arms
            .iter()
            .map(|a| sous_api::ArmCommand::hold(a.pose))
            .collect()
    };
    assert_eq!(
        obs.arms[0].wrench_t, 0.0,
        "an estimate exists before the first step"
    );
    last_wt = obs.arms[0].wrench_t;
    for _ in 0..1000 {
        s.step(&hold).expect("step");
        s.observe(&mut obs).expect("observe");
        assert_eq!(obs.audio.channels, 4);
        assert_eq!(obs.audio.first_frame as usize, frames);
        frames += obs.audio.frames();
        if obs.arms[0].wrench_t != last_wt {
            wrench_updates += 1;
            last_wt = obs.arms[0].wrench_t;
        }
        assert!(
            obs.audio
                .samples
                .iter()
                .all(|v| v.is_finite() && v.abs() <= 1.0)
        );
    }
    assert_eq!(frames, 44100);
    assert_eq!(wrench_updates, 100);
    assert!((s.now() - 1.0).abs() < 1e-9);
    // At rest in air the wrench reads a bias of a few newtons, not zero, and no contact.
    let f = obs.arms[0].wrench.force.norm();
    assert!(f > 0.05 && f < 6.0, "bias {f}");
    let gt = s.ground_truth().expect("gt");
    assert_eq!(gt.contact, ContactState::InAir);
    assert_eq!(gt.food.as_deref(), Some("tomato"));
    // A wrong number of commands is refused.
    assert!(s.step(&hold[..1]).is_err());
}

#[test]
fn ground_truth_follows_a_cut() {
    let mut s = sim("cucumber", 5, false);
    let mut seen = std::collections::HashSet::new();
    run_plan(
        &mut s,
        CutPlan {
            slices: 1,
            ..CutPlan::default()
        },
        20.0,
        |sim, _| {
            seen.insert(sim.ground_truth().expect("gt").contact);
        },
    )
    .expect("steps");
    for c in [
        ContactState::InAir,
        ContactState::SlicingObject,
        ContactState::HittingBoard,
    ] {
        assert!(seen.contains(&c), "{c:?} never happened: {seen:?}");
    }
    let gt = s.ground_truth().expect("gt");
    assert_eq!(gt.slices.len(), 1);
    assert!(gt.peak_force > 5.0);
}

fn with_faults(faults: Vec<Fault>) -> SimBackend {
    SimBackend::from_setup_file_with(
        setup_path(),
        &SimOptions {
            seed: 3,
            food: Some("cucumber".into()),
            faults,
            ..Default::default()
        },
    )
    .expect("builds")
}

#[test]
fn faults_happen_when_asked() {
    let mut s = with_faults(vec![
        Fault::MicDropout {
            mic: "board_a".into(),
            start: 0.2,
            duration: Some(0.1),
        },
        Fault::WrenchStall {
            arm: "knife".into(),
            start: 0.5,
            duration: Some(0.2),
        },
        Fault::WrenchSpike {
            arm: "knife".into(),
            at: 0.8,
            force: [0.0, 0.0, 150.0],
        },
        Fault::NanSample {
            stream: FaultStream::Wrench("knife".into()),
            at: 0.9,
        },
        Fault::NanSample {
            stream: FaultStream::Mic("tong".into()),
            at: 0.95,
        },
    ]);
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let hold: Vec<_> = obs
        .arms
        .iter()
        .map(|a| sous_api::ArmCommand::hold(a.pose))
        .collect();
    let (mut dropout_zero, mut stalled, mut spiked, mut nan_w, mut nan_a) =
        (true, true, false, false, false);
    let mut wt_at_stall = None;
    for _ in 0..1000 {
        s.step(&hold).expect("step");
        s.observe(&mut obs).expect("observe");
        let t = obs.t;
        let a = &obs.audio;
        if t > 0.2 + 1e-9 && t < 0.3 - 1e-9 {
            dropout_zero &= (0..a.frames()).all(|n| a.samples[n * 4 + 2] == 0.0);
        }
        if t > 0.5 && t < 0.7 {
            let wt = *wt_at_stall.get_or_insert(obs.arms[0].wrench_t);
            stalled &= obs.arms[0].wrench_t == wt;
        }
        spiked |= obs.arms[0].wrench.force.z > 100.0;
        nan_w |= obs.arms[0].wrench.force.x.is_nan();
        nan_a |= a.samples.iter().any(|v| v.is_nan());
    }
    assert!(dropout_zero && stalled && spiked && nan_w && nan_a);
    // After the stall the stream moves on.
    assert!(obs.arms[0].wrench_t > 0.9);
}

#[test]
fn every_food_file_loads_and_the_classes_are_complete() {
    let lib = FoodLibrary::new(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../foods"));
    let names = lib.names().expect("food folder");
    let mut training = 0;
    for n in &names {
        let spec = lib.load(n).expect("loads");
        if spec.novel {
            assert!(
                ["peach", "pear", "jalapeno"].contains(&n.as_str()),
                "{n} is marked novel"
            );
        } else {
            training += 1;
        }
        if !spec.cuttable {
            assert!(
                spec.dmp.phi_x == 0.0 && spec.dmp.phi_z == 0.0 || n == "lemon_frozen",
                "{n}"
            );
        }
        // Each draws and has a body.
        let mut s = sim(n, 1, false);
        let st = s.food_state().expect("food");
        assert!(st.food.length > 0.0 && st.food.max_height() > 0.0);
        let mut obs = Observation::default();
        s.observe(&mut obs).expect("observe");
    }
    assert_eq!(training, 25, "{names:?}");
    for must in [
        "cucumber_old",
        "tomato_old",
        "lemon_frozen",
        "tofu",
        "corn",
        "spaghetti_squash",
    ] {
        assert!(names.iter().any(|n| n == must), "{must} missing");
    }
}

#[test]
fn each_seed_draws_another_instance() {
    let a = sim("potato", 1, false).food_state().expect("food").food;
    let b = sim("potato", 2, false).food_state().expect("food").food;
    assert!(a.e_star != b.e_star && a.length != b.length);
}

#[test]
fn setup_errors_are_located() {
    let text = std::fs::read_to_string(setup_path()).expect("setup");
    let bad = text.replacen("substeps: 10,", "substeps: ten,", 1);
    match SimSetup::from_str(&bad, std::path::Path::new("sim.ron")) {
        Err(SimError::Syntax { line, col, .. }) => {
            let expected = text
                .lines()
                .position(|l| l.contains("substeps: 10,"))
                .expect("line")
                + 1;
            assert_eq!(line, expected);
            assert!(col > 1);
        }
        other => panic!("{other:?}"),
    }
    let unknown = text.replacen("substeps: 10,", "substeps: 10, gravity: 9.81,", 1);
    assert!(matches!(
        SimSetup::from_str(&unknown, std::path::Path::new("sim.ron")),
        Err(SimError::Syntax { .. })
    ));
    let zero = text.replacen("control_rate: 1000.0,", "control_rate: 0.0,", 1);
    let e = SimSetup::from_str(&zero, std::path::Path::new("sim.ron"))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("control_rate"), "{e}");
    let fault = text.replacen(
        "faults: [],",
        "faults: [MicDropout(mic: \"nose\", start: 0.0, duration: None)],",
        1,
    );
    let e = SimSetup::from_str(&fault, std::path::Path::new("sim.ron"))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("nose"), "{e}");
    let food = SimBackend::from_setup_file_with(
        setup_path(),
        &SimOptions {
            food: Some("cucumbr".into()),
            ..Default::default()
        },
    );
    let e = food.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("did you mean `cucumber"), "{e}");
}

/// Every rate, count and size of a setup file is bounded to its documented range (RON's `NaN` and
/// `inf` literals included), and the message names the file and the field; the robot description
/// it names must be a tree with arms of seven joints.
#[test]
fn hostile_setup_values_are_refused_naming_the_field() {
    let text = std::fs::read_to_string(setup_path()).expect("setup");
    let mic = "Mic(name: \"tong\", mount: Tong, gain_db: 0.0, highpass_hz: 40.0, resonance_hz: 4500.0, noise_floor_dbfs: -66.0),";
    let many_mics: String = (0..17)
        .map(|i| mic.replace("\"tong\"", &format!("\"m{i}\"")))
        .collect();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "audio_rate: 44100.0,",
            "audio_rate: 1e10,".into(),
            "audio_rate",
        ),
        (
            "control_rate: 1000.0,",
            "control_rate: 0.001,".into(),
            "control_rate",
        ),
        (
            "control_rate: 1000.0,",
            "control_rate: NaN,".into(),
            "control_rate",
        ),
        ("substeps: 10,", "substeps: 100000,".into(), "substeps"),
        (
            "contact_thresholds: (20.0, 20.0, 20.0, 25.0, 25.0, 25.0),",
            "contact_thresholds: (NaN, 20.0, 20.0, 25.0, 25.0, 25.0),".into(),
            "wrench.contact_thresholds[0]",
        ),
        (
            "payload_error: (0.1, 0.5),",
            "payload_error: (0.1, NaN),".into(),
            "wrench.payload_error[1]",
        ),
        ("rate: 100.0,", "rate: inf,".into(), "wrench.rate"),
        (
            "base: Pose(xyz: (0.55, -0.55, 0.0)",
            "base: Pose(xyz: (NaN, -0.55, 0.0)".into(),
            "arms[0] (`knife`).base.xyz[0]",
        ),
        (
            "cartesian_mass: 1.5,",
            "cartesian_mass: 1e9,".into(),
            "cartesian_mass",
        ),
        (
            "size: (0.35, 0.25, 0.02),",
            "size: (0.35, 0.25, 1e-9),".into(),
            "board.size[2]",
        ),
        (
            "Mode(hz: 255.0,",
            "Mode(hz: NaN,".into(),
            "knife.modes[0].hz",
        ),
        (
            "gain_spread_db: 3.0,",
            "gain_spread_db: -inf,".into(),
            "gain_spread_db",
        ),
        (
            "faults: [],",
            "faults: [WrenchStall(arm: \"knife\", start: NaN, duration: None)],".into(),
            "faults[0].start",
        ),
        (
            "faults: [],",
            "faults: [MicDropout(mic: \"tong\", start: 1.0, duration: Some(inf))],".into(),
            "faults[0].duration",
        ),
        (
            "idle_hz: 95.0,",
            "idle_hz: 1e30,".into(),
            "ego_noise.idle_hz",
        ),
        (
            "food: Some(\"cucumber\"),",
            "food: Some(\"../x\"),".into(),
            "food must be a food name",
        ),
        (mic, many_mics, "20 microphones; at most 16"),
    ];
    for (from, to, says) in &cases {
        assert!(text.contains(from), "sim.ron holds `{from}`");
        let bad = text.replacen(from, to, 1);
        match SimSetup::from_str(&bad, std::path::Path::new("sim.ron")) {
            Err(e @ SimError::Invalid { .. }) => {
                let shown = e.to_string();
                assert!(
                    shown.starts_with("sim.ron: ") && shown.contains(says),
                    "{to}: {shown}"
                );
            }
            other => panic!("{to}: {other:?}"),
        }
    }
    // The robot description: a joint that is its own parent, and a flange that is not a link.
    let dir = std::env::temp_dir().join(format!("sous-sim-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let urdf = std::fs::read_to_string(setup_path().with_file_name("panda.urdf")).expect("urdf");
    let own_parent = urdf.replacen(
        "<child link=\"panda_link2\"/>",
        "<child link=\"panda_link1\"/>",
        1,
    );
    assert_ne!(own_parent, urdf);
    std::fs::write(dir.join("panda.urdf"), own_parent).expect("write");
    let setup_file = dir.join("sim.ron");
    let setup = SimSetup::from_str(&text, &setup_file).expect("the shipped setup");
    let e = setup.check_robot(&setup_file).expect_err("cycle");
    assert!(e.to_string().contains("both parent and child"), "{e}");
    std::fs::write(dir.join("panda.urdf"), &urdf).expect("write");
    assert!(setup.check_robot(&setup_file).is_ok());
    let flange = text.replacen(
        "flange_link: \"panda_link8\"",
        "flange_link: \"panda_link3\"",
        1,
    );
    let setup = SimSetup::from_str(&flange, &setup_file).expect("parses");
    let e = setup.check_robot(&setup_file).expect_err("3 joints");
    assert!(e.to_string().contains("has 3 movable joints"), "{e}");
}
