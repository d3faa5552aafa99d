//! The microphones as a person would listen to them: one WAV per event class and microphone (written
//! under the test target's temporary folder), and checks by level and spectrum that the classes differ
//! the way `reference/cutting-physics.md` §4 says.

mod common;

use nalgebra::{Isometry3, Vector3};
use sous_api::{ArmCommand, Backend, ContactState, Observation};
use sous_sim::SimBackend;
use std::collections::HashMap;

/// Audio of one staged episode, per channel, with the true contact state per frame.
struct Take {
    channels: Vec<Vec<f32>>,
    labels: Vec<ContactState>,
    names: Vec<String>,
    fs: f64,
}

/// The sums of squares of `x`'s first difference and of `x`.
fn square_sums(x: &[f64]) -> (f64, f64) {
    let d: f64 = x.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
    let e: f64 = x.iter().map(|v| v.powi(2)).sum();
    (d, e)
}

/// RMS of `x` (0 when empty).
fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v.powi(2)).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// Spectral centroid estimate (Hz) from the square sums of a signal's difference `d` and of the
/// signal `e` at `fs`: fs/(2π)·rms(Δx)/rms(x).
fn centroid_of(d: f64, e: f64, fs: f64) -> f64 {
    fs / (2.0 * std::f64::consts::PI) * (d / e.max(1e-30)).sqrt()
}

/// Spectral centroid estimate (Hz) of `x` at `fs`.
fn centroid_hz(x: &[f64], fs: f64) -> f64 {
    let (d, e) = square_sums(x);
    centroid_of(d, e, fs)
}

impl Take {
    /// Channel `ch`'s samples from `from` to `to` (clamped to what was recorded).
    fn samples(&self, ch: usize, from: usize, to: usize) -> Vec<f64> {
        let x = &self.channels[ch];
        x[from.min(x.len())..to.min(x.len())]
            .iter()
            .map(|v| f64::from(*v))
            .collect()
    }

    fn rms(&self, ch: usize, from: usize, to: usize) -> f64 {
        rms(&self.samples(ch, from, to))
    }

    /// Spectral centroid estimate (Hz): fs/(2π)·rms(Δx)/rms(x).
    fn centroid(&self, ch: usize, from: usize, to: usize) -> f64 {
        centroid_hz(&self.samples(ch, from, to), self.fs)
    }

    fn first(&self, state: ContactState) -> Option<usize> {
        self.labels.iter().position(|l| *l == state)
    }

    fn mic(&self, name: &str) -> usize {
        self.names.iter().position(|n| n == name).expect("mic")
    }

    fn write_wav(&self, event: &str, from: usize, to: usize) {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("sim_wavs");
        std::fs::create_dir_all(&dir).expect("wav folder");
        for (ch, name) in self.names.iter().enumerate() {
            let spec = hound::WavSpec {
                channels: 1,
                sample_rate: self.fs as u32,
                bits_per_sample: 16,
                sample_format: hound::SampleFormat::Int,
            };
            let mut w = hound::WavWriter::create(dir.join(format!("{event}_{name}.wav")), spec)
                .expect("wav");
            for v in &self.channels[ch][from..to.min(self.channels[ch].len())] {
                w.write_sample((v.clamp(-1.0, 1.0) * 32767.0).round() as i16)
                    .expect("sample");
            }
            w.finalize().expect("wav");
        }
    }
}

/// Drives the knife along `path(t) -> (position, stiffness)` for `secs`, the tong holding still.
fn stage(
    mut s: SimBackend,
    secs: f64,
    mut path: impl FnMut(f64, &Vector3<f64>) -> (Vector3<f64>, f64),
) -> Take {
    let names: Vec<String> = s.info().mics.iter().map(|m| m.name.clone()).collect();
    let nch = names.len();
    let fs = s.info().audio_rate;
    let mut take = Take {
        channels: vec![Vec::new(); nch],
        labels: Vec::new(),
        names,
        fs,
    };
    let mut obs = Observation::default();
    s.observe(&mut obs).expect("observe");
    let k = s.knife_arm();
    let rot = obs.arms[k].pose.rotation;
    let holds: Vec<ArmCommand> = obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
    while s.now() < secs {
        let (p, stiff) = path(s.now(), &obs.arms[k].pose.translation.vector);
        let mut cmds = holds.clone();
        let mut c = ArmCommand::hold(Isometry3::from_parts(p.into(), rot));
        c.stiffness[..3].copy_from_slice(&[stiff, stiff, stiff]);
        cmds[k] = c;
        s.step(&cmds).expect("step");
        s.observe(&mut obs).expect("observe");
        let label = s.ground_truth().expect("gt").contact;
        for f in obs.audio.samples.chunks(nch) {
            for (ch, v) in f.iter().enumerate() {
                take.channels[ch].push(*v);
            }
            take.labels.push(label);
        }
    }
    take
}

/// Moves in a straight line from `a` towards `b` at `speed`, starting at `t0`.
fn line(a: Vector3<f64>, b: Vector3<f64>, speed: f64, t0: f64, t: f64) -> Vector3<f64> {
    let d = b - a;
    let s = ((t - t0).max(0.0) * speed).min(d.norm());
    a + d.normalize() * s
}

fn ms(fs: f64, t: f64) -> usize {
    (t * fs / 1000.0) as usize
}

struct Events {
    air: Take,
    board_hit: Take,
    hard_hit: Take,
    soft_hit: Take,
    waxy_scrape: Take,
    board_scrape: Take,
    slicing: Take,
}

fn knife_start(s: &SimBackend) -> Vector3<f64> {
    s.tool_pose(s.knife_arm()).expect("pose").translation.vector
}

/// The shipped setup without its kitchen background: the listening test compares the event classes
/// with each other in fixed windows, where a kitchen transient would land by chance
/// (`the_kitchen_is_heard_most_under_the_board` hears the background on its own).
fn sim(food: &str, seed: u64, audio: bool) -> sous_sim::SimBackend {
    let mut setup = sous_sim::SimSetup::from_file(&common::setup_path()).expect("setup");
    setup.background = None;
    let dir = common::setup_path()
        .parent()
        .expect("the setup's folder")
        .to_path_buf();
    let options = sous_sim::SimOptions {
        seed,
        food: Some(food.into()),
        no_audio: !audio,
        ..Default::default()
    };
    sous_sim::SimBackend::new(setup, &dir, &options).expect("the repository's setup builds")
}

/// The kitchen's background reaches every microphone, the under-board ones most: the same empty-board
/// episode with and without it, the knife held still.
#[test]
fn the_kitchen_is_heard_most_under_the_board() {
    let run = |kitchen: bool| {
        let mut setup = sous_sim::SimSetup::from_file(&common::setup_path()).expect("setup");
        if !kitchen {
            setup.background = None;
        }
        let bg = setup.background;
        let dir = common::setup_path().parent().expect("folder").to_path_buf();
        let options = sous_sim::SimOptions {
            seed: 5,
            empty_board: true,
            ..Default::default()
        };
        let s = sous_sim::SimBackend::new(setup, &dir, &options).expect("builds");
        let start = knife_start(&s);
        let take = stage(s, 4.0, |_, _| (start, 600.0));
        let rms = (0..take.channels.len())
            .map(|ch| take.rms(ch, 0, usize::MAX))
            .collect::<Vec<_>>();
        (rms, bg)
    };
    let ((with, bg), (without, _)) = (run(true), run(false));
    let bg = bg.expect("the shipped setup has a kitchen");
    assert!(bg.events_per_s > 0.0);
    eprintln!("4 s at rest, RMS with the kitchen {with:?}, without {without:?}");
    for (ch, (w, wo)) in with.iter().zip(&without).enumerate() {
        assert!(w > wo, "microphone {ch}: {w} vs {wo}");
    }
    // Under the board (channels 2 and 3) the kitchen is heard at least 3 dB over the floor.
    assert!(
        with[2] > 1.4 * without[2] && with[3] > 1.4 * without[3],
        "{with:?} {without:?}"
    );
}

fn events() -> Events {
    let top = 0.02;
    // In air: sawing motions well above the board.
    let s = sim("cucumber", 21, true);
    let p0 = knife_start(&s);
    let air = stage(s, 2.0, |t, _| {
        (
            p0 + Vector3::new(
                0.0,
                0.02 * (2.0 * std::f64::consts::PI * t).sin(),
                -0.05 * t.min(1.0),
            ),
            600.0,
        )
    });
    // Board hit: down at 30 mm/s onto an empty part of the board, then held.
    let s = sim("cucumber", 22, true);
    let p0 = knife_start(&s);
    let spot = Vector3::new(0.35, -0.05, top + 0.05);
    let board_hit = stage(s, 4.5, |t, _| {
        let a = line(p0, spot, 0.25, 0.0, t);
        if t < 2.0 {
            (a, 600.0)
        } else {
            (
                line(spot, spot - Vector3::new(0.0, 0.0, 0.1), 0.03, 2.0, t),
                600.0,
            )
        }
    });
    // Object hits: down at 30 mm/s onto a hard (frozen lemon) and a soft (lemon) food.
    let hit = |food: &str, seed: u64| {
        let s = sim(food, seed, true);
        let st = s.food_state().expect("food");
        let top = st.board_top + st.food.section(st.food.x_center).expect("section").top();
        let p0 = knife_start(&s);
        let spot = Vector3::new(st.food.x_center, st.food.y, top + 0.03);
        stage(s, 4.5, move |t, _| {
            if t < 2.0 {
                (line(p0, spot, 0.25, 0.0, t), 600.0)
            } else {
                (
                    line(spot, spot - Vector3::new(0.0, 0.0, 0.06), 0.03, 2.0, t),
                    600.0,
                )
            }
        })
    };
    let hard_hit = hit("lemon_frozen", 23);
    let soft_hit = hit("lemon", 24);
    // Scraping the waxy skin of an apple: a light press, sliding left and right across the edge (the
    // paper's object scrapes), which does not slice.
    let s = sim("apple", 25, true);
    let st = s.food_state().expect("food");
    let atop = st.board_top + st.food.section(st.food.x_center).expect("section").top();
    let p0 = knife_start(&s);
    let spot = Vector3::new(st.food.x_center, st.food.y, atop + 0.02);
    let waxy_scrape = stage(s, 5.0, move |t, _| {
        if t < 2.0 {
            (line(p0, spot, 0.25, 0.0, t), 600.0)
        } else {
            let z = atop - 0.004;
            (
                Vector3::new(
                    spot.x + 0.015 * (2.0 * std::f64::consts::PI * 0.5 * (t - 2.0)).sin(),
                    spot.y,
                    z.max(spot.z - 0.03 * (t - 2.0)),
                ),
                600.0,
            )
        }
    });
    // Scraping the board: pressed down about 10 N, sliding along the edge at up to 6 cm/s.
    let s = sim("cucumber", 26, true);
    let p0 = knife_start(&s);
    let spot = Vector3::new(0.35, -0.05, top + 0.02);
    let board_scrape = stage(s, 5.0, move |t, _| {
        if t < 2.0 {
            (line(p0, spot, 0.25, 0.0, t), 600.0)
        } else {
            let z = (spot.z - 0.03 * (t - 2.0)).max(top - 0.017);
            (
                Vector3::new(
                    spot.x,
                    spot.y + 0.03 * (2.0 * std::f64::consts::PI * 0.3 * (t - 2.0)).sin(),
                    z,
                ),
                600.0,
            )
        }
    });
    // Slicing a carrot (crisp), sawing.
    let s = sim("carrot", 28, true);
    let mut slicing_take = None;
    let st = s.food_state().expect("food");
    let x = st.food.x_max - 0.03;
    let ctop = st.board_top + st.food.section(x).expect("section").top();
    let p0 = knife_start(&s);
    let spot = Vector3::new(x, st.food.y, ctop + 0.02);
    let mut z_cmd = spot.z;
    let take = stage(s, 6.0, |t, now| {
        if t < 2.0 {
            (line(p0, spot, 0.25, 0.0, t), 600.0)
        } else {
            z_cmd = (z_cmd - 0.02e-3).max(now.z - 0.04);
            (
                Vector3::new(
                    spot.x,
                    spot.y + 0.015 * (2.0 * std::f64::consts::PI * (t - 2.0)).sin(),
                    z_cmd,
                ),
                600.0,
            )
        }
    });
    slicing_take.get_or_insert(take);
    Events {
        air,
        board_hit,
        hard_hit,
        soft_hit,
        waxy_scrape,
        board_scrape,
        slicing: slicing_take.expect("take"),
    }
}

#[test]
fn event_classes_sound_as_the_reference_says() {
    let e = events();
    let fs = e.air.fs;
    let w = ms(fs, 100.0);
    let mut levels: HashMap<&str, Vec<f64>> = HashMap::new();
    let air_from = ms(fs, 1200.0);
    e.air.write_wav("in_air", air_from, air_from + 4 * w);
    let mics = ["knife_handle", "tong", "board_a", "board_b"];
    levels.insert(
        "in_air",
        mics.iter()
            .map(|m| e.air.rms(e.air.mic(m), air_from, air_from + w))
            .collect(),
    );
    // "In air" is never silent: the motors hum on the arm-mounted microphones.
    let h = e.air.mic("knife_handle");
    assert!(
        e.air.rms(h, air_from, air_from + w) > 10f64.powf(-60.0 / 20.0),
        "in air is silent"
    );

    let hb = e
        .board_hit
        .first(ContactState::HittingBoard)
        .expect("the knife hit the board");
    e.board_hit
        .write_wav("hitting_board", hb.saturating_sub(w / 2), hb + 4 * w);
    levels.insert(
        "hitting_board",
        mics.iter()
            .map(|m| e.board_hit.rms(e.board_hit.mic(m), hb, hb + w))
            .collect(),
    );
    let quiet_before: Vec<f64> = mics
        .iter()
        .map(|m| e.board_hit.rms(e.board_hit.mic(m), hb - 2 * w, hb - w))
        .collect();
    let later: Vec<f64> = mics
        .iter()
        .map(|m| e.board_hit.rms(e.board_hit.mic(m), hb + 4 * w, hb + 5 * w))
        .collect();
    for (i, m) in mics.iter().enumerate().skip(2) {
        let hit = levels["hitting_board"][i];
        eprintln!(
            "board hit on {m}: {:.1} dB over the approach, {:.1} dB over what remains 0.4 s later",
            20.0 * (hit / quiet_before[i]).log10(),
            20.0 * (hit / later[i]).log10()
        );
        // Loud on the under-board microphones…
        assert!(
            hit > 10.0 * quiet_before[i],
            "{m}: board hit not 20 dB over the approach"
        );
        // …and brief.
        assert!(hit > 5.0 * later[i], "{m}: board hit rings on");
    }
    let board_centroid = e.board_hit.centroid(e.board_hit.mic("board_a"), hb, hb + w);

    let hh = e
        .hard_hit
        .first(ContactState::HittingObject)
        .expect("hard hit");
    let sh = e
        .soft_hit
        .first(ContactState::HittingObject)
        .expect("soft hit");
    e.hard_hit
        .write_wav("hitting_object_hard", hh.saturating_sub(w / 2), hh + 4 * w);
    e.soft_hit
        .write_wav("hitting_object_soft", sh.saturating_sub(w / 2), sh + 4 * w);
    levels.insert(
        "hitting_object_hard",
        mics.iter()
            .map(|m| e.hard_hit.rms(e.hard_hit.mic(m), hh, hh + w))
            .collect(),
    );
    levels.insert(
        "hitting_object_soft",
        mics.iter()
            .map(|m| e.soft_hit.rms(e.soft_hit.mic(m), sh, sh + w))
            .collect(),
    );
    let soft_before = e.soft_hit.rms(h, sh - 2 * w, sh - w);
    let hard_before = e.hard_hit.rms(h, hh - 2 * w, hh - w);
    eprintln!(
        "soft hit (lemon) on the handle: {:.1} dB over the approach; hard hit (frozen lemon): {:.1} dB",
        20.0 * (levels["hitting_object_soft"][0] / soft_before).log10(),
        20.0 * (levels["hitting_object_hard"][0] / hard_before).log10()
    );
    // A soft hit on citrus looks like air; a hard one clicks.
    assert!(
        levels["hitting_object_soft"][0] < 2.0 * soft_before,
        "soft hit is loud"
    );
    assert!(
        levels["hitting_object_hard"][0] > 3.0 * hard_before,
        "hard hit is quiet"
    );

    let ws = e
        .waxy_scrape
        .labels
        .iter()
        .enumerate()
        .filter(|(_, l)| **l == ContactState::ScrapingObject)
        .map(|(i, _)| i)
        .nth(ms(fs, 300.0))
        .expect("scraping the apple");
    e.waxy_scrape.write_wav("scraping_object", ws, ws + 4 * w);
    levels.insert(
        "scraping_object",
        mics.iter()
            .map(|m| e.waxy_scrape.rms(e.waxy_scrape.mic(m), ws, ws + w))
            .collect(),
    );
    let bs = e
        .board_scrape
        .labels
        .iter()
        .enumerate()
        .filter(|(_, l)| **l == ContactState::ScrapingBoard)
        .map(|(i, _)| i)
        .nth(ms(fs, 400.0))
        .expect("scraping the board");
    e.board_scrape.write_wav("scraping_board", bs, bs + 4 * w);
    levels.insert(
        "scraping_board",
        mics.iter()
            .map(|m| e.board_scrape.rms(e.board_scrape.mic(m), bs, bs + w))
            .collect(),
    );
    eprintln!(
        "scrape apple {:?} board {:?} air {:?}",
        levels["scraping_object"], levels["scraping_board"], levels["in_air"]
    );
    // A scrape on waxy skin is faint (close to in air); a board scrape is not.
    assert!(
        levels["scraping_object"][0] < 2.0 * levels["in_air"][0],
        "waxy scrape is loud"
    );
    assert!(
        levels["scraping_board"][2] > 4.0 * levels["in_air"][2],
        "board scrape is faint"
    );

    let sl = e
        .slicing
        .labels
        .iter()
        .enumerate()
        .filter(|(_, l)| **l == ContactState::SlicingObject)
        .map(|(i, _)| i)
        .nth(ms(fs, 500.0))
        .expect("slicing the carrot");
    e.slicing.write_wav("slicing_object", sl, sl + 4 * w);
    levels.insert(
        "slicing_object",
        mics.iter()
            .map(|m| e.slicing.rms(e.slicing.mic(m), sl, sl + w))
            .collect(),
    );
    let slice_centroid = e.slicing.centroid(h, sl, sl + w);
    eprintln!("slicing levels {:?}", levels["slicing_object"]);
    let air_centroid = e.air.centroid(h, air_from, air_from + w);
    eprintln!(
        "centroid (handle): in air {air_centroid:.0} Hz, slicing a carrot {slice_centroid:.0} Hz; board hit (board_a) {board_centroid:.0} Hz"
    );
    // Fracture crackle is broadband: slicing a crisp food is brighter and louder than the motor hum.
    assert!(slice_centroid > 1.5 * air_centroid);
    assert!(levels["slicing_object"][0] > 2.0 * levels["in_air"][0]);

    let mut rows: Vec<_> = levels.iter().collect();
    rows.sort_by_key(|(k, _)| *k);
    eprintln!(
        "{:>22} {}",
        "RMS dBFS",
        mics.map(|m| format!("{m:>13}")).join("")
    );
    for (k, v) in rows {
        eprintln!(
            "{k:>22} {}",
            v.iter()
                .map(|x| format!("{:>13.1}", 20.0 * x.max(1e-9).log10()))
                .collect::<String>()
        );
    }
}

/// RMS of the knife-handle microphone over half a second of a crack that grows steadily through a
/// crisp food, everything else quiet.
fn crackle_rms(skin_e_star: f64, crack_e_star: f64, crack_toughness: f64, crack_rate: f64) -> f64 {
    let x = crackle_samples(
        skin_e_star,
        crack_e_star,
        crack_toughness,
        crack_rate,
        None,
        1.0,
        "knife_handle",
    );
    rms(&x)
}

/// Half a second of microphone `mic` while a crack grows steadily through a food with the acoustics
/// `food` (none: the engine's defaults), everything else quiet; `ego` scales both arms' motor noise.
fn crackle_samples(
    skin_e_star: f64,
    crack_e_star: f64,
    crack_toughness: f64,
    crack_rate: f64,
    food: Option<&sous_sim::audio::FoodAcoustics>,
    ego: f64,
    mic: &str,
) -> Vec<f64> {
    use sous_sim::audio::{AcousticInput, AudioEngine};
    use sous_sim::cutting::KnifeReport;
    let setup = sous_sim::SimSetup::from_file(&common::setup_path()).expect("setup");
    let gains = vec![0.0; setup.mics.len()];
    let mut seed_rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(7);
    let noise = sous_sim::rng::Noise::from_rng(&mut seed_rng);
    let mut engine = AudioEngine::new(&setup, &gains, [ego, ego], food, None, noise);
    let input = AcousticInput {
        knife: KnifeReport {
            embedded: true,
            crack_rate,
            ..Default::default()
        },
        food_e_star: skin_e_star,
        crack_e_star,
        crack_toughness,
        food_crispness: 1.0,
        food_loss: 0.2,
        food_width: 0.05,
        ..Default::default()
    };
    let ch = setup
        .mics
        .iter()
        .position(|m| m.name == mic)
        .expect("the microphone");
    let n = setup.mics.len();
    let mut out = Vec::new();
    let mut samples = Vec::new();
    for _ in 0..500 {
        out.clear();
        engine.render(&input, 0.001, &mut out);
        samples.extend(out.chunks(n).map(|frame| f64::from(frame[ch])));
    }
    samples
}

/// Each fracture class sounds as the reference describes it: crisp tissue snaps in bright clicks,
/// fibres give in lower, longer bursts, soft tissue tears dully and quietly; stiffer cell walls ring
/// higher.
#[test]
fn fracture_classes_sound_apart() {
    use sous_sim::audio::FoodAcoustics;
    use sous_sim::food::Fracture;
    let food = |fracture: Fracture, bar_speed: f64| FoodAcoustics {
        modes: Vec::new(),
        fracture,
        bar_speed,
        texture: 5e-6,
    };
    // The crackle's own centroid and level: its power and its difference's power over those of the
    // same engine without a crack (the noise floor), without motor noise.
    let powers = |x: &[f64]| {
        let (d, e) = square_sums(x);
        (d, e, x.len() as f64)
    };
    let sound = |f: &FoodAcoustics| {
        let (dw, ew, n) = powers(&crackle_samples(
            3e6,
            3e6,
            200.0,
            2e-3,
            Some(f),
            0.0,
            "knife_handle",
        ));
        let (d0, e0, _) = powers(&crackle_samples(
            3e6,
            3e6,
            200.0,
            0.0,
            Some(f),
            0.0,
            "knife_handle",
        ));
        let (d, e) = ((dw - d0).max(0.0), (ew - e0).max(1e-30));
        (centroid_of(d, e, 44_100.0), (e / n).sqrt())
    };
    let (crisp, crisp_rms) = sound(&food(Fracture::Crisp, 60.0));
    let (fibrous, _) = sound(&food(Fracture::Fibrous, 60.0));
    let (soft, soft_rms) = sound(&food(Fracture::Soft, 60.0));
    let (stiff, _) = sound(&food(Fracture::Crisp, 300.0));
    let (layered, _) = sound(&food(Fracture::Layered, 60.0));
    eprintln!(
        "centroids: crisp {crisp:.0} Hz (stiff {stiff:.0}), fibrous {fibrous:.0}, soft {soft:.0}"
    );
    assert!(
        crisp > 1.3 * fibrous && fibrous > 1.3 * soft,
        "{crisp} {fibrous} {soft}"
    );
    assert!(stiff > 1.2 * crisp, "{stiff} vs {crisp}");
    // Soft tissue tears quietly; layers give in clusters of crisp clicks, at a crisp click's pitch.
    assert!(crisp_rms > 5.0 * soft_rms, "{crisp_rms} vs {soft_rms}");
    assert!((layered / crisp - 1.0).abs() < 0.25, "{layered} vs {crisp}");
}

/// The knife arm's vibration passes through the edge into a food the tongs hold, and the tong
/// microphone hears it through the food's body modes: a food whose modes lie higher sounds higher.
#[test]
fn a_held_food_rings_its_body_modes_in_the_tongs() {
    use sous_sim::audio::{AcousticInput, AudioEngine, FoodAcoustics};
    use sous_sim::cutting::{KnifeReport, TongReport};
    use sous_sim::food::Fracture;
    use sous_sim::setup::Mode;
    let pressing = |hz: Option<f64>| {
        let setup = sous_sim::SimSetup::from_file(&common::setup_path()).expect("setup");
        let gains = vec![0.0; setup.mics.len()];
        let mut seed_rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let noise = sous_sim::rng::Noise::from_rng(&mut seed_rng);
        let food = FoodAcoustics {
            modes: hz.map_or(Vec::new(), |hz| {
                vec![Mode {
                    hz,
                    zeta: 0.05,
                    gain: 1.0,
                }]
            }),
            fracture: Fracture::Crisp,
            bar_speed: 60.0,
            texture: 5e-6,
        };
        let mut engine = AudioEngine::new(&setup, &gains, [1.0, 1.0], Some(&food), None, noise);
        let mic = |name: &str| {
            setup
                .mics
                .iter()
                .position(|m| m.name == name)
                .expect("the microphone")
        };
        let (ch, handle) = (mic("tong"), mic("knife_handle"));
        let n = setup.mics.len();
        let input = AcousticInput {
            knife: KnifeReport {
                food_normal: 4.0,
                ..Default::default()
            },
            tong: TongReport {
                holding: true,
                ..Default::default()
            },
            knife_arm_speed: 0.5,
            food_e_star: 3e6,
            food_loss: 0.1,
            food_width: 0.05,
            ..Default::default()
        };
        let (mut out, mut x, mut h) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..300 {
            out.clear();
            engine.render(&input, 0.001, &mut out);
            x.extend(out.chunks(n).map(|frame| f64::from(frame[ch])));
            h.extend(out.chunks(n).map(|frame| f64::from(frame[handle])));
        }
        (x, h)
    };
    // The runs draw the same noise: what a body adds is the difference, sample by sample.
    let ((low, handle), (high, _), (none, _)) = (
        pressing(Some(300.0)),
        pressing(Some(1500.0)),
        pressing(None),
    );
    let added = |x: &[f64]| {
        x.iter()
            .zip(&none)
            .map(|(a, b)| a - b)
            .collect::<Vec<f64>>()
    };
    let (low, high) = (added(&low), added(&high));
    let (cl, ch) = (centroid_hz(&low, 44_100.0), centroid_hz(&high, 44_100.0));
    eprintln!(
        "tong while the knife presses, what the body adds: 300 Hz body {cl:.0} Hz, rms {:.5}; 1500 Hz body {ch:.0} Hz, rms {:.5}; the handle {:.5}",
        rms(&low),
        rms(&high),
        rms(&handle)
    );
    assert!(ch > 1.4 * cl, "{cl} vs {ch}");
    assert!(rms(&low) > 1e-4, "the body is heard");
    // A passive path passes no more than drives it: what the body adds stays below the knife's own
    // vibration at its handle.
    assert!(rms(&low) < rms(&handle) && rms(&high) < rms(&handle));
}

#[test]
fn the_crackle_of_a_crack_is_the_flesh_it_runs_through_not_the_skin() {
    // The crackle's own level: what a growing crack adds, in power, over the same input without one
    // (the microphones' noise floor).
    let crackle = |skin: f64, flesh: f64| {
        let with = crackle_rms(skin, flesh, 30.0, 2e-3);
        let without = crackle_rms(skin, flesh, 30.0, 0.0);
        (with * with - without * without).max(0.0).sqrt()
    };
    // A watermelon: its rind about 10 MPa, its flesh about 0.25 MPa.
    let flesh = crackle(10e6, 0.25e6);
    assert!(flesh > 0.0, "a growing crack crackles");
    // The skin's modulus does not change the crackle of a crack in the flesh…
    let other_skin = crackle(1e6, 0.25e6);
    assert!(
        (20.0 * (flesh / other_skin).log10()).abs() < 0.5,
        "{flesh} vs {other_skin}"
    );
    // …while the flesh's does, as √E: a crack through 10 MPa is 16 dB (10·log10(40)) louder.
    let stiff = crackle(10e6, 10e6);
    let db = 20.0 * (stiff / flesh).log10();
    assert!((db - 16.0).abs() < 1.5, "{db:.1} dB");
}
