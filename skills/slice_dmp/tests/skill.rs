//! The `dmp.slice_dmp` skill node, built from parameters and ticked against a still arm.

use std::path::Path;

use sous_api::nalgebra::{Isometry3, Translation3, UnitQuaternion};
use sous_api::{
    ArmCommand, ArmCommands, ArmInfo, ArmState, AudioBlock, BackendInfo, Blackboard, BuildContext,
    Capabilities, ClockKind, Factory, KeyAccess, NodeKind, NodeParams, NodeSpec, Observation,
    RegisterError, Registrar, Skill, Status, TickContext, Value,
};
use sous_slice_dmp::SliceDmp;
use sous_slice_dmp::skill::{self, NODE_NAME, phi_from_food_file};

fn backend() -> BackendInfo {
    let arm = |name: &str| ArmInfo {
        name: name.into(),
        base: Isometry3::identity(),
        tool: name.into(),
        joints: Vec::new(),
    };
    BackendInfo {
        name: "test".into(),
        arms: vec![arm("tong"), arm("knife")],
        mics: Vec::new(),
        audio_rate: 0.0,
        wrench_rate: 100.0,
        control_period: 0.001,
        clock: ClockKind::Simulated,
        capabilities: Capabilities::default(),
    }
}

fn params(extra: &str) -> String {
    let mut fields = vec![
        ("arm", "\"knife\"".to_string()),
        ("dmp", "\"stroke.dmp.ron\"".to_string()),
        ("phi_from", "\"\"".to_string()),
        ("phi_key", "\"phi\"".to_string()),
        ("strokes", "0".to_string()),
        ("frame", "\"world\"".to_string()),
        ("landing", "0.02".to_string()),
        ("landing_speed", "0.02".to_string()),
        ("plane_gain", "0.0".to_string()),
        ("plane_limit", "0.004".to_string()),
    ];
    for kv in extra.split(';').filter(|s| !s.is_empty()) {
        let (k, v) = kv.split_once('=').expect("k=v");
        match fields.iter_mut().find(|f| f.0 == k) {
            Some(f) => f.1 = v.to_string(),
            None => fields.push((k, v.to_string())),
        }
    }
    let body: Vec<String> = fields.iter().map(|(k, v)| format!("{k}: {v}")).collect();
    format!("#![enable(implicit_some)]\n({})", body.join(", "))
}

struct Rig {
    skill: Box<dyn Skill>,
    blackboard: Blackboard,
    obs: Observation,
    commands: ArmCommands,
    t: f64,
}

fn start_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.4, -0.1, 0.2),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.3),
    )
}

fn rig(extra: &str) -> Result<Rig, sous_api::BuildError> {
    let info = backend();
    let mut blackboard = Blackboard::new();
    let base = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut ctx = BuildContext::new(&info, &mut blackboard, base, &[]);
    let p = skill::Params::parse(&params(extra))?;
    let skill: Box<dyn Skill> = Box::new(skill::build(p, &mut ctx)?);
    let uses = ctx.take_key_uses();
    assert!(
        uses.iter()
            .any(|k| k.access == KeyAccess::ReadIfSet && k.param.as_deref() == Some("phi_key")),
        "the skill declares that it reads `phi_key` when it is set: {uses:?}"
    );
    let pose = start_pose();
    let state = ArmState {
        pose,
        ..ArmState::default()
    };
    Ok(Rig {
        skill,
        blackboard,
        obs: Observation {
            t: 0.0,
            arms: vec![ArmState::default(), state],
            audio: AudioBlock::default(),
            streams: Vec::new(),
        },
        commands: ArmCommands::new(vec![
            ArmCommand::hold(Isometry3::identity()),
            ArmCommand::hold(pose),
        ]),
        t: 0.0,
    })
}

impl Rig {
    /// Ticks `n` times (starting on the first) and returns each commanded knife target and status.
    fn run(&mut self, n: usize, start: bool) -> Vec<(Isometry3<f64>, Status)> {
        let mut out = Vec::with_capacity(n);
        if start {
            let mut ctx = TickContext {
                t: self.t,
                dt: 0.001,
                scope_start: 0.0,
                obs: &self.obs,
                blackboard: &mut self.blackboard,
                commands: &mut self.commands,
            };
            self.skill.start(&mut ctx).expect("start");
        }
        for _ in 0..n {
            self.t += 0.001;
            let mut ctx = TickContext {
                t: self.t,
                dt: 0.001,
                scope_start: 0.0,
                obs: &self.obs,
                blackboard: &mut self.blackboard,
                commands: &mut self.commands,
            };
            let status = self.skill.tick(&mut ctx).expect("tick");
            out.push((self.commands.as_slice()[1].target, status));
        }
        out
    }
}

fn steps_per_stroke() -> usize {
    let dmp = SliceDmp::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("stroke.dmp.ron"))
        .expect("stroke loads");
    (dmp.duration() / 0.001).round() as usize
}

#[test]
fn the_skill_slices_down_in_world_x_and_z_and_holds_y_and_orientation() {
    let mut r = rig("phi_x=3.0;phi_z=1.5").expect("builds");
    let per = steps_per_stroke();
    let out = r.run(2 * per, true);
    let p0 = start_pose();
    assert!(out.iter().all(|(_, s)| *s == Status::Running));
    let xs: Vec<f64> = out
        .iter()
        .map(|(p, _)| p.translation.x - p0.translation.x)
        .collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        ((hi - lo) / 2.0 - 0.03).abs() < 1.5e-3,
        "lateral amplitude {}",
        (hi - lo) / 2.0
    );
    let dz1 = out[per - 1].0.translation.z - p0.translation.z;
    let dz2 = out[2 * per - 1].0.translation.z - p0.translation.z;
    assert!(
        (dz1 + 0.015).abs() < 0.5e-3 && (dz2 + 0.030).abs() < 1e-3,
        "{dz1} {dz2}"
    );
    for (p, _) in &out {
        assert_eq!(p.translation.y, p0.translation.y);
        assert_eq!(p.rotation, p0.rotation);
    }
    // The other arm's command is untouched.
    assert_eq!(r.commands.as_slice()[0].target, Isometry3::identity());
}

#[test]
fn the_plane_hold_pushes_back_against_a_steady_sideways_offset_up_to_its_limit() {
    let p0 = start_pose();
    // The arm is held 2 mm off the plane along world y (pushed there by a food's sloped top).
    let offset = |r: &mut Rig| {
        r.obs.arms[1].pose.translation.y = p0.translation.y + 0.002;
    };
    let mut free = rig("phi_x=3.0;phi_z=1.5").expect("builds");
    let mut held = rig("phi_x=3.0;phi_z=1.5;plane_gain=10.0;plane_limit=0.004").expect("builds");
    free.run(1, true);
    held.run(1, true);
    offset(&mut free);
    offset(&mut held);
    let free_out = free.run(1000, false);
    let held_out = held.run(1000, false);
    // After 50 ms the correction is about gain × offset × time = 1 mm; after a second it is held
    // at its limit; the strokes along x and z are the same as without it.
    let dy = |out: &[(Isometry3<f64>, Status)], k: usize| out[k].0.translation.y - p0.translation.y;
    assert!(
        (dy(&held_out, 49) + 0.001).abs() < 1e-4,
        "{}",
        dy(&held_out, 49)
    );
    assert!(
        (dy(&held_out, 999) + 0.004).abs() < 1e-12,
        "{}",
        dy(&held_out, 999)
    );
    for ((a, _), (b, _)) in free_out.iter().zip(&held_out) {
        assert_eq!(
            a.translation.y, p0.translation.y,
            "off: the target keeps the plane"
        );
        assert_eq!(
            (a.translation.x, a.translation.z),
            (b.translation.x, b.translation.z)
        );
    }
}

#[test]
fn a_phi_on_the_blackboard_takes_over_from_the_next_stroke() {
    let mut r = rig("phi_x=3.0;phi_z=1.5").expect("builds");
    let per = steps_per_stroke();
    let first = r.run(10, true);
    let key = r.blackboard.key("phi").expect("declared at build");
    r.blackboard
        .set(key, Value::Vector(vec![3.0, 0.5]))
        .expect("vector");
    let rest = r.run(2 * per - 10, false);
    let z = |p: &Isometry3<f64>| p.translation.z - start_pose().translation.z;
    let end1 = z(&rest[per - 11].0);
    let end2 = z(&rest[2 * per - 11].0);
    assert!(
        (end1 + 0.015).abs() < 0.5e-3,
        "first stroke keeps phi_z 1.5: {end1}"
    );
    assert!(
        (end2 - end1 + 0.005).abs() < 0.5e-3,
        "second stroke uses phi_z 0.5: {}",
        end2 - end1
    );
    assert_eq!(first.len(), 10);
}

#[test]
fn over_the_floor_the_knife_lands_at_the_landing_speed() {
    // A 10 cm stroke plunges; the board lies 8 cm under the start, the landing zone 2 cm above it.
    let mut r = rig("phi_x=1.0;phi_z=10.0;floor_key=\"board\"").expect("builds");
    let key = r.blackboard.key("board").expect("declared at build");
    let mut board = start_pose();
    board.translation.z -= 0.08;
    r.blackboard.set(key, Value::Pose(board)).expect("pose");
    let out = r.run(steps_per_stroke(), true);
    let dt = backend().control_period;
    let zs: Vec<f64> = out.iter().map(|(p, _)| p.translation.z).collect();
    let top = board.translation.z + 0.02;
    let speed = |w: &[f64]| (w[0] - w[1]) / dt;
    assert!(
        zs.windows(2).any(|w| w[1] > top && speed(w) > 0.05),
        "above the zone the stroke descends fast"
    );
    for w in zs.windows(2).filter(|w| w[1] < top - 1e-9) {
        assert!(
            speed(w) <= 0.02 + 1e-9,
            "{} m/s in the landing zone",
            speed(w)
        );
    }
    assert!(
        zs.iter().any(|z| *z < top - 0.005),
        "the target goes on down into the zone"
    );
}

#[test]
fn a_limited_skill_succeeds_after_its_strokes() {
    let mut r = rig("strokes=1").expect("builds");
    let per = steps_per_stroke();
    let out = r.run(per, true);
    assert!(out[..per - 1].iter().all(|(_, s)| *s == Status::Running));
    assert_eq!(out[per - 1].1, Status::Success);
}

#[test]
fn bad_parameters_are_refused_naming_the_parameter() {
    let refused = |extra: &str| match rig(extra) {
        Ok(_) => panic!("`{extra}` should be refused"),
        Err(e) => e,
    };
    let e = refused("arm=\"spoon\"");
    assert_eq!(e.param.as_deref(), Some("arm"));
    let e = refused("dmp=\"missing.dmp.ron\"");
    assert_eq!(e.param.as_deref(), Some("dmp"));
    assert!(e.message.contains("missing.dmp.ron"), "{}", e.message);
    let e = refused("phi_from=\"no_such_food.ron\"");
    assert_eq!(e.param.as_deref(), Some("phi_from"));
}

fn foods() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../foods")
}

#[test]
fn phi_comes_from_the_food_files_dmp_section() {
    let path = foods().join("cucumber.ron");
    let phi = phi_from_food_file(&path).expect("phi");
    // Whatever `sous tune` last wrote into the file's `dmp` section.
    let food = sous_food::FoodFile::from_file(&path).expect("cucumber");
    assert_eq!((phi.x, phi.z), (food.dmp.phi_x, food.dmp.phi_z));
    // The skill built from a food file uses its φ: a stroke goes down phi_z.
    let mut r = rig("phi_from=\"../../foods/cucumber.ron\"").expect("builds");
    let per = steps_per_stroke();
    let out = r.run(per, true);
    let dz = out[per - 1].0.translation.z - start_pose().translation.z;
    assert!(
        (dz + phi.z / 100.0).abs() < 0.5e-3,
        "phi_z {} cm per stroke: {dz}",
        phi.z
    );
}

#[test]
fn a_bad_food_file_is_refused_at_its_line_and_column() {
    let dir = std::env::temp_dir().join(format!("sous-slice-dmp-food-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bad.ron");
    let text = std::fs::read_to_string(foods().join("cucumber.ron")).expect("cucumber");
    std::fs::write(&path, text.replacen("phi_x:", "phi_y:", 1)).expect("write");
    let e = phi_from_food_file(&path).expect_err("unknown field");
    let line = text
        .lines()
        .position(|l| l.contains("phi_x:"))
        .expect("cucumber has phi_x")
        + 1;
    assert!(e.starts_with(&format!("{}:{line}:", path.display())), "{e}");
    assert!(e.contains("phi_y"), "{e}");
    let missing = refused_with(&format!("phi_from={:?}", path.with_file_name("none.ron")));
    assert_eq!(missing.param.as_deref(), Some("phi_from"));
    assert!(missing.message.contains("none.ron"), "{}", missing.message);
    std::fs::remove_dir_all(&dir).ok();
}

fn refused_with(extra: &str) -> sous_api::BuildError {
    match rig(extra) {
        Ok(_) => panic!("`{extra}` should be refused"),
        Err(e) => e,
    }
}

#[derive(Default)]
struct Names(Vec<NodeSpec>);

impl Registrar for Names {
    fn register(&mut self, spec: NodeSpec, factory: Factory) -> Result<(), RegisterError> {
        assert_eq!(factory.kind(), spec.kind);
        self.0.push(spec);
        Ok(())
    }
}

#[test]
fn the_package_registers_the_skill() {
    use sous_api::Package;
    let mut names = Names::default();
    sous_slice_dmp::DmpPackage
        .register(&mut names)
        .expect("registers");
    assert_eq!(names.0.len(), 1);
    assert_eq!(names.0[0].name, NODE_NAME);
    assert_eq!(names.0[0].kind, NodeKind::Skill);
    assert_eq!(sous_slice_dmp::DmpPackage.id(), "sous.dmp");
    assert!(
        names.0[0]
            .params
            .iter()
            .all(|p| !p.doc.is_empty() && (p.default.is_some() || p.optional))
    );
}
