//! `sous tune` and `sous bench cutting` end to end, on the simulator with tiny budgets: the answer
//! does not depend on threads or shards, the food file takes the answer and keeps the rest, the
//! benchmark writes its three files, and bad input exits 2 saying why.

use crate::support::scratch;
use sous_api::{Backend, Value};
use sous_framework::build::build_tree;
use sous_framework::executor::{Executor, RunOptions};
use sous_framework::{LoadOptions, load_tree};
use sous_sim::{SimBackend, SimOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn sous_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sous"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("sous runs")
}

fn ok(o: &Output) -> String {
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "stdout:\n{out}\nstderr:\n{err}");
    out.into_owned()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A copy of what a cutting trial reads (trees, setup, foods, the DMP), so that a test may write its
/// food files.
fn project_copy() -> PathBuf {
    let dir = scratch();
    for sub in ["trees", "robots", "foods", "skills/slice_dmp"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        for e in std::fs::read_dir(root().join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ron" || x == "urdf") {
                std::fs::copy(&p, dir.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    dir
}

/// The smallest searches that still have two candidates per generation and, for shards, two
/// restarts: one slice of carrot on one seed.
const TINY: &[&str] = &["tune", "--food", "carrot", "--slices", "1", "--seeds", "1"];

fn tiny(extra: &[&str]) -> Vec<String> {
    TINY.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn run(dir: &Path, args: &[String]) -> String {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&sous_in(dir, &args))
}

#[test]
fn tune_gives_the_same_phi_on_one_and_two_threads() {
    let dir = scratch();
    let (a, b) = (dir.join("1.json"), dir.join("2.json"));
    for (threads, out) in [("1", &a), ("2", &b)] {
        run(
            &root(),
            &tiny(&[
                "--restarts",
                "1",
                "--generations",
                "2",
                "--population",
                "3",
                "--threads",
                threads,
                "--dry-run",
                "--json",
                out.to_str().unwrap(),
            ]),
        );
    }
    let (a, b) = (json(&a), json(&b));
    let answer = &a["answers"][0];
    assert_eq!(answer["food"], "carrot");
    // The current φ and 2 generations of 3 candidates, each on one seed (fewer when a candidate
    // repeats).
    let episodes = answer["episodes"].as_u64().unwrap();
    assert!((2..=7).contains(&episodes), "{answer}");
    assert!(answer["after"]["x"].is_array(), "{answer}");
    assert_eq!(a, b, "1 thread and 2 threads disagree");
}

#[test]
fn two_shards_merged_equal_one_run_and_wrong_sets_of_shards_are_refused() {
    let dir = project_copy();
    let search = ["--restarts", "2", "--generations", "1", "--population", "2"];
    let whole = dir.join("whole.json");
    let mut one = tiny(&search);
    one.extend(["--dry-run", "--json", whole.to_str().unwrap()].map(String::from));
    run(&dir, &one);
    let shards = dir.join("shards");
    for k in ["1/2", "2/2"] {
        let mut args = tiny(&search);
        args.extend(["--shard", k, "--out", shards.to_str().unwrap()].map(String::from));
        let out = run(&dir, &args);
        assert!(
            out.contains(&format!("shard {k} runs 1 of 2 units")),
            "{out}"
        );
    }
    let (s1, s2) = (
        shards.join("tune-shard-1-of-2.json"),
        shards.join("tune-shard-2-of-2.json"),
    );
    let merged = dir.join("merged.json");
    let merge = |files: &[&Path], extra: &[&str]| {
        let mut args: Vec<&str> = vec!["tune", "--merge"];
        args.extend(files.iter().map(|p| p.to_str().unwrap()));
        args.extend(extra);
        sous_in(&dir, &args)
    };
    ok(&merge(
        &[&s2, &s1],
        &["--dry-run", "--json", merged.to_str().unwrap()],
    ));
    assert_eq!(
        json(&merged),
        json(&whole),
        "two shards merged differ from one run"
    );

    let refused = |o: Output, says: &str| {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(says), "expected `{says}` in: {err}");
    };
    refused(merge(&[&s1], &["--dry-run"]), "missing shard 2 of 2");
    refused(merge(&[&s1, &s1], &["--dry-run"]), "both hold shard 1");
    // A shard of another search: other seeds.
    let mut foreign = json(&s2);
    foreign["spec"]["seeds"] = serde_json::json!([2]);
    let foreign_file = dir.join("foreign.json");
    std::fs::write(&foreign_file, foreign.to_string()).unwrap();
    refused(
        merge(&[&s1, &foreign_file], &["--dry-run"]),
        "its `seeds[0]` differs",
    );
    refused(
        merge(&[&s1, &dir.join("nowhere.json")], &[]),
        "nowhere.json: cannot read",
    );
    // An endless device is read only up to the cap, not until memory runs out.
    if Path::new("/dev/zero").exists() {
        refused(
            merge(&[&s1, Path::new("/dev/zero")], &[]),
            "/dev/zero: cannot read",
        );
    }
    // A food file edited after the shards ran: its φ would be written over a file they did not see.
    let food = dir.join("foods/carrot.ron");
    let text = std::fs::read_to_string(&food).unwrap();
    std::fs::write(&food, format!("{text}\n")).unwrap();
    refused(merge(&[&s1, &s2], &[]), "changed since the shards ran");
}

#[test]
fn tune_writes_phi_and_its_provenance_into_the_food_file_keeping_the_rest() {
    let dir = project_copy();
    let food = dir.join("foods/carrot.ron");
    let before = std::fs::read_to_string(&food).unwrap();
    let answer = dir.join("answer.json");
    let out = run(
        &dir,
        &tiny(&[
            "--restarts",
            "1",
            "--generations",
            "1",
            "--population",
            "2",
            "--json",
            answer.to_str().unwrap(),
        ]),
    );
    assert!(out.contains("foods/carrot.ron: φ written"), "{out}");
    let after = std::fs::read_to_string(&food).unwrap();
    // Everything outside the `dmp` entry is as it was, comments included.
    let (start, end) = sous_tune::food_file::dmp_span(&before, &food).unwrap();
    let (start2, end2) = sous_tune::food_file::dmp_span(&after, &food).unwrap();
    assert_eq!(&before[..start], &after[..start2]);
    assert_eq!(&before[end..], &after[end2..]);
    assert!(
        after.starts_with("// carrot: simulator material"),
        "{after}"
    );
    let parsed = sous_food::FoodFile::from_str(&after, &food).unwrap();
    let old = sous_food::FoodFile::from_str(&before, &food).unwrap();
    let tuned = parsed.dmp.tuned.as_ref().expect("provenance");
    let a = &json(&answer)["answers"][0];
    assert_eq!(parsed.dmp.phi_x, a["after"]["x"][0].as_f64().unwrap());
    assert_eq!(parsed.dmp.phi_z, a["after"]["x"][1].as_f64().unwrap());
    assert_eq!(
        tuned.objective,
        a["after"]["score"]["value"].as_f64().unwrap()
    );
    assert_eq!(tuned.before, (old.dmp.phi_x, old.dmp.phi_z));
    // The source of the values before any search, however often the food was tuned since.
    let original = old
        .dmp
        .tuned
        .as_ref()
        .map_or(&old.dmp.source, |t| &t.previous_source);
    assert_eq!(&tuned.previous_source, original);
    assert_eq!(tuned.seeds, vec![1]);
    assert_eq!(tuned.episodes, a["episodes"].as_u64().unwrap());
    assert!(
        tuned.command.starts_with("sous tune --food carrot") && tuned.command.contains("--seeds 1"),
        "{}",
        tuned.command
    );
    assert_eq!(tuned.date.len(), 10);
    assert_eq!(parsed.material, old.material);
}

#[test]
fn bench_cutting_writes_json_markdown_and_png() {
    let dir = scratch();
    let (j, m, p) = (dir.join("t.json"), dir.join("t.md"), dir.join("t.png"));
    let out = ok(&sous_in(
        &root(),
        &[
            "bench",
            "cutting",
            "--foods",
            "carrot",
            "--trials",
            "1",
            "--slices",
            "1",
            "--json",
            j.to_str().unwrap(),
            "--markdown",
            m.to_str().unwrap(),
            "--plot",
            p.to_str().unwrap(),
        ],
    ));
    assert!(out.contains("seeds 1001..=1001"), "{out}");
    let t = json(&j);
    assert_eq!(t["seeds"], serde_json::json!([1001]));
    let row = &t["rows"][0];
    assert_eq!(row["food"], "carrot");
    assert_eq!(row["paper"]["without_adaptation"], 3.98);
    for column in ["unadapted", "tuned"] {
        let cell = &row["results"][column];
        assert_eq!(cell["trials"], 1, "{row}");
        assert!(cell["mean_s_per_slice"].as_f64().unwrap() > 0.0, "{row}");
    }
    let (u, f) = (
        row["results"]["unadapted"]["mean_s_per_slice"]
            .as_f64()
            .unwrap(),
        row["results"]["tuned"]["mean_s_per_slice"]
            .as_f64()
            .unwrap(),
    );
    let change = row["change_pct"]["tuned"].as_f64().unwrap();
    assert!((change - 100.0 * (f - u) / u).abs() < 1e-9);
    assert_eq!(
        t["summary"]["tuned"]["mean_change_pct"].as_f64(),
        Some(change)
    );
    let md = std::fs::read_to_string(&m).unwrap();
    assert!(md.contains("| food | paper set |"), "{md}");
    assert!(md.contains("| carrot | trained | 3.98 | 2.03 |"), "{md}");
    let png = std::fs::read(&p).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian, after the chunk's length and type.
    assert_eq!(&png[12..16], b"IHDR");
    let (w, h) = (
        u32::from_be_bytes(png[16..20].try_into().unwrap()),
        u32::from_be_bytes(png[20..24].try_into().unwrap()),
    );
    assert_eq!((w, h), (1400, 700));
}

/// The trials of `tune` and `bench cutting` leave the microphones out and hand φ to the slicing
/// skill on the blackboard; `sous run` hears everything and reads φ from the food file. Both must cut
/// the same slices at the same times.
#[test]
fn phi_on_the_blackboard_without_audio_cuts_as_phi_from_the_food_file_with_audio() {
    let run = |no_audio: bool, phi: Option<[f64; 2]>| {
        let sim = SimBackend::from_setup_file_with(
            root().join("robots/sim.ron"),
            &SimOptions {
                seed: 3,
                food: Some("carrot".into()),
                no_audio,
                ..Default::default()
            },
        )
        .unwrap();
        let info = sim.info().clone();
        let safety = sim.setup().safety.clone();
        let reg = crate::support::builtin_registry();
        let mut overrides = vec![
            ("food".to_string(), "carrot".to_string()),
            ("slices".into(), "1".into()),
        ];
        if phi.is_some() {
            overrides.push(("phi_from".into(), String::new()));
        }
        let options = LoadOptions {
            overrides,
            backend: Some(info.clone()),
            ..Default::default()
        };
        let tree = load_tree(&root().join("trees/cut.ron"), &reg, &options).unwrap();
        let mut built = build_tree(&tree, &reg, &info, &root()).unwrap();
        if let Some([x, z]) = phi {
            let key = built.blackboard.key("phi").unwrap();
            built
                .blackboard
                .set(key, Value::Vector(vec![x, z]))
                .unwrap();
        }
        let paths = tree.leaves.iter().map(|l| l.path.clone()).collect();
        let (report, _) = Executor::new(sim, built, paths, RunOptions::new(120.0, safety))
            .unwrap()
            .run();
        (report.slices, report.peak_force, report.t_end)
    };
    let food = sous_food::FoodFile::from_file(&root().join("foods/carrot.ron")).unwrap();
    let from_file = run(false, None);
    let on_board = run(true, Some([food.dmp.phi_x, food.dmp.phi_z]));
    assert_eq!(from_file.0.len(), 1, "{from_file:?}");
    assert_eq!(from_file, on_board);
}

#[test]
fn bad_tune_and_bench_input_exits_2_saying_why() {
    let dir = scratch();
    let out = dir.join("o");
    let out = out.to_str().unwrap();
    for (args, says) in [
        (
            vec!["--food", "carrot", "--shard", "0/2", "--out", out],
            "shards count from 1",
        ),
        (
            vec!["--food", "carrot", "--shard", "3/2", "--out", out],
            "within 1..=2",
        ),
        (
            vec!["--food", "carrot", "--shard", "1/0", "--out", out],
            "count must be within",
        ),
        (
            vec!["--food", "carrot", "--shard", "x", "--out", out],
            "is not K/N",
        ),
        (
            vec!["--food", "carrot", "--shard", "1/2"],
            "--out DIR or --shard-out FILE",
        ),
        (
            vec!["--food", "carrot", "--threads", "0"],
            "within 1..=1024",
        ),
        (
            vec!["--food", "carrot", "--generations", "100000"],
            "within 1..=500",
        ),
        (
            vec!["--food", "carrot", "--population", "1"],
            "within 2..=256",
        ),
        (vec!["--food", "carrot", "--seeds", "0"], "within 1..=100"),
        (vec!["--food", "carrot", "--slices", "0"], "within 1..=100"),
        (
            vec!["--food", "no_such_food"],
            "unknown food `no_such_food`",
        ),
        (vec!["--food", "../etc"], "food name"),
        (vec!["--food", "corn"], "uncuttable"),
        (vec!["--foods", "carrot,carrot"], "named twice"),
        (vec![], "which food?"),
        (
            vec![
                "--foods",
                "all",
                "--seeds",
                "100",
                "--restarts",
                "64",
                "--generations",
                "500",
            ],
            "at most 1000000",
        ),
        (vec!["--merge", "nowhere.json"], "nowhere.json: cannot read"),
        (
            vec!["--merge", "a.json", "--seeds", "2"],
            "cannot be used with",
        ),
    ] {
        let mut all = vec!["tune"];
        all.extend(&args);
        let o = sous_in(&root(), &all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {err}");
        assert!(err.contains(says), "{all:?}: expected `{says}` in: {err}");
    }
    for (args, says) in [
        (vec!["--threads", "0"], "within 1..=1024"),
        (
            vec!["--foods", "no_such_food", "--trials", "1"],
            "no_such_food",
        ),
        (vec!["--trials", "0"], "within 1..=1000"),
    ] {
        let mut all = vec!["bench", "cutting"];
        all.extend(&args);
        let o = sous_in(&root(), &all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {err}");
        assert!(err.contains(says), "{all:?}: expected `{says}` in: {err}");
    }
}
