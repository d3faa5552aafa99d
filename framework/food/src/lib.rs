//! The food file format: the serde types of a `foods/*.ron` file, and reading one with located errors.
//!
//! A food file holds the simulator material (each value a default and a range to draw from, with its
//! source), the shape and size, and the slicing DMP parameters φ₁ˣ, φ₁ᶻ. The simulator
//! (`sous-sim`) draws food instances from it; the slicing skill (`sous-slice-dmp`) reads its φ. Both
//! read the file through this crate, so there is one definition of the format and a skill does not
//! link the simulator to read it.
//!
//! ```no_run
//! use sous_food::FoodFile;
//!
//! let food = FoodFile::from_file("foods/cucumber.ron".as_ref())?;
//! println!("{}: phi_x {} cm, phi_z {} cm", food.name, food.dmp.phi_x, food.dmp.phi_z);
//! # Ok::<(), sous_food::FoodError>(())
//! ```
//!
//! Every error names the file, and a syntax or schema error its line and column
//! (`foods/cucumber.ron:12:5: unexpected field …`); unknown fields are refused.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why a food file could not be used: it cannot be read, it does not parse, or a value is wrong. The
/// set is complete (not `non_exhaustive`), so that a caller maps each case onto its own errors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FoodError {
    /// The file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        message: String,
    },
    /// The file does not parse or does not match the format.
    #[error("{path}:{line}:{col}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What the parser said.
        message: String,
    },
    /// The file parses but a value is out of range or inconsistent.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// A value with the range an episode draws it from: `(default, min, max)`, or a single number for a
/// value that does not vary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "RangeText")]
pub struct Range(pub f64, pub f64, pub f64);

/// The two ways a food file writes a [`Range`].
#[derive(Deserialize)]
#[serde(untagged)]
enum RangeText {
    Fixed(f64),
    Drawn(f64, f64, f64),
}

impl From<RangeText> for Range {
    fn from(t: RangeText) -> Range {
        match t {
            RangeText::Fixed(v) => Range::fixed(v),
            RangeText::Drawn(d, lo, hi) => Range(d, lo, hi),
        }
    }
}

/// How a food breaks under the edge, which sets the sound of its fracture
/// (`reference/cutting-physics.md` §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fracture {
    /// Brittle cells that snap one by one (apple, carrot, cucumber): short broadband clicks.
    Crisp,
    /// Fibres and strings that give way in runs (celery, broccoli stalk, mango): clusters of longer,
    /// lower bursts.
    Fibrous,
    /// Layers that break one after another (onion, bread crust): crisp clicks in clusters.
    Layered,
    /// Soft tissue that tears quietly (tofu, tomato flesh, banana): a few dull, low bursts.
    Soft,
}

impl Range {
    /// A fixed value.
    pub fn fixed(v: f64) -> Range {
        Range(v, v, v)
    }

    /// Whether all three are finite and `min <= default <= max`.
    pub fn is_valid(&self) -> bool {
        let Range(d, lo, hi) = *self;
        d.is_finite() && lo.is_finite() && hi.is_finite() && lo <= hi && d >= lo && d <= hi
    }
}

/// Shape and size of a food (mm), lying with its long axis along world x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A cylinder lying on its side.
    Cylinder {
        /// Diameter (mm).
        diameter: Range,
        /// Length (mm).
        length: Range,
    },
    /// A cone lying on its side (carrot, jalapeño): diameter falls linearly from the left end (−x) to the
    /// cut end (+x).
    Cone {
        /// Diameter at the thick end (mm).
        base_diameter: Range,
        /// Diameter at the thin end (mm).
        tip_diameter: Range,
        /// Length (mm).
        length: Range,
    },
    /// An ellipsoid (sphere when all equal).
    Ellipsoid {
        /// Length along x (mm).
        length: Range,
        /// Width along y (mm).
        width: Range,
        /// Height (mm).
        height: Range,
    },
    /// A rectangular block (tofu, bread, cheese).
    Block {
        /// Length along x (mm).
        length: Range,
        /// Width along y (mm).
        width: Range,
        /// Height (mm).
        height: Range,
    },
}

/// The simulator material of a food, per `reference/cutting-physics.md` §2.3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density (kg/m³).
    pub density: Range,
    /// Young's modulus of the flesh (MPa).
    pub youngs_mpa: Range,
    /// Poisson's ratio.
    pub poisson: Range,
    /// Flesh fracture toughness R (J/m²).
    pub toughness: Range,
    /// Skin or rind toughness R_s (J/m²), which sets the initiation force.
    pub skin_toughness: Range,
    /// Thickness of the skin or rind (mm); below it the flesh toughness applies.
    pub skin_thickness: Range,
    /// Toughness of the rind layer once the skin is broken (J/m²); the flesh toughness when `None`.
    #[serde(default)]
    pub rind_toughness: Option<Range>,
    /// Blade–flesh friction coefficient.
    pub friction: Range,
    /// Knife-on-skin friction coefficient.
    pub skin_friction: Range,
    /// Crispness 0–1 (fracture acoustic emission rate).
    pub crispness: Range,
    /// Loss factor η (contact damping, path attenuation, the damping of the food's body modes).
    pub loss_factor: Range,
    /// Roughness gain of the skin under a scraping knife.
    pub skin_roughness: Range,
    /// How the food breaks, which sets its fracture sound; `Crisp` from crispness 0.5 up, `Soft`
    /// below, when `None`.
    #[serde(default)]
    pub fracture: Option<Fracture>,
    /// Correlation length of the skin's surface profile (µm): a waxy skin is smooth down to a few
    /// micrometres, so scraping it hisses; fuzz or a rough peel is coarse, so it rumbles. 5 µm when
    /// `None`.
    #[serde(default)]
    pub texture_um: Option<Range>,
    /// Membrane tension of a taut skin (N/m), 0 when none.
    #[serde(default)]
    pub membrane_tension: f64,
    /// Wall thickness of a hollow food (mm); solid when `None`.
    #[serde(default)]
    pub hollow_wall: Option<Range>,
    /// Diameter of a rigid stone at the centre (mm), which no knife cuts.
    #[serde(default)]
    pub stone_diameter: Option<Range>,
    /// Young's modulus of a rind or crust that is much stiffer than the flesh (MPa): it sets the hit
    /// (sound and indentation) until the skin breaks; the flesh modulus when `None`.
    #[serde(default)]
    pub skin_youngs_mpa: Option<Range>,
    /// Whole-body stiffness under a knife (N/mm) where the modulus does not give it (a spongy peel);
    /// `0.05·E*·width` when `None`.
    #[serde(default)]
    pub body_stiffness: Option<Range>,
    /// Where the values come from (publications, or "estimate").
    pub sources: String,
}

/// The slicing DMP parameters of a food (the paper's φ₁ˣ, φ₁ᶻ, cm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DmpParams {
    /// φ₁ˣ: lateral amplitude (cm).
    pub phi_x: f64,
    /// φ₁ᶻ: downward height displacement per stroke (cm).
    pub phi_z: f64,
    /// Where they come from.
    pub source: String,
    /// How `sous tune` found them, when it did: enough to run the search again and to judge the
    /// result (`docs/tuning.md`). Absent in hand-written entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tuned: Option<Tuning>,
}

/// The provenance of φ found by `sous tune`: the search that found them and what it measured, written
/// into the food file beside the values so that the file says where its numbers come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tuning {
    /// The `sous tune` command that ran the search, without its sharding flags (every shard ran the
    /// same search).
    pub command: String,
    /// The simulator seeds each candidate was tried on: each seed draws one instance of the food
    /// from its ranges. Benchmarks measure on other seeds.
    pub seeds: Vec<u64>,
    /// Slices cut per trial.
    pub slices: u32,
    /// Independent searches (restarts) of which the best was kept.
    pub restarts: u32,
    /// Generations per restart.
    pub generations: u32,
    /// Candidates per generation.
    pub population: u32,
    /// Trials run for this food, all restarts together.
    pub episodes: u64,
    /// The objective of the kept φ: mean time per slice (s, robot time) over the seeds; every trial
    /// cut every slice within tolerance below the force limit.
    pub objective: f64,
    /// φ₁ˣ, φ₁ᶻ (cm) before the search.
    pub before: (f64, f64),
    /// The same objective for φ before the search, when every trial of it succeeded.
    pub before_objective: Option<f64>,
    /// The `source` of φ before the search.
    pub previous_source: String,
    /// The day the result was written (UTC, `YYYY-MM-DD`).
    pub date: String,
    /// The version of sous that ran the search.
    pub sous: String,
}

/// One food file, written `Food(name: …, …)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Food")]
pub struct FoodFile {
    /// Class name (the file stem).
    pub name: String,
    /// Whether a kitchen knife under the arm's force budget can cut it.
    pub cuttable: bool,
    /// Novel classes are kept out of training (the paper's held-out foods).
    pub novel: bool,
    /// The fresh class this one is an aged or frozen variant of.
    #[serde(default)]
    pub variant_of: Option<String>,
    /// Shape and size.
    pub shape: Shape,
    /// Material.
    pub material: Material,
    /// Slicing DMP parameters.
    pub dmp: DmpParams,
    /// Free-form notes.
    #[serde(default)]
    pub notes: String,
}

impl FoodFile {
    /// Reads and checks a food file.
    pub fn from_file(path: &Path) -> Result<FoodFile, FoodError> {
        let text = sous_api::input::read_text(path).map_err(|e| FoodError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        FoodFile::from_str(&text, path)
    }

    /// Parses and checks the text of a food file; `path` names it in errors.
    pub fn from_str(text: &str, path: &Path) -> Result<FoodFile, FoodError> {
        let food: FoodFile =
            ron::Options::default()
                .from_str(text)
                .map_err(|e: ron::error::SpannedError| FoodError::Syntax {
                    path: path.to_path_buf(),
                    line: e.span.start.line,
                    col: e.span.start.col,
                    message: e.code.to_string(),
                })?;
        food.validate(path)?;
        Ok(food)
    }

    /// Checks every value against its documented range ([`limits`], `docs/inputs.md`): each range
    /// `(default, min, max)` finite with `min <= default <= max` inside its field's range (a food
    /// between 5 mm and 0.5 m, for instance), Poisson's ratio in [0, 0.499], crispness in [0, 1], loss
    /// factor in [0.001, 1], φ in 0..=10 cm, the name a plain class name. The message names the field.
    pub fn validate(&self, path: &Path) -> Result<(), FoodError> {
        self.check().map_err(|message| FoodError::Invalid {
            path: path.to_path_buf(),
            message,
        })
    }

    fn check(&self) -> Result<(), String> {
        use limits::*;
        class_name("name", &self.name)?;
        if let Some(v) = &self.variant_of {
            class_name("variant_of", v)?;
        }
        let m = &self.material;
        let mut ranges = vec![
            ("material.density", m.density, DENSITY, "kg/m³"),
            ("material.youngs_mpa", m.youngs_mpa, YOUNGS_MPA, "MPa"),
            ("material.toughness", m.toughness, TOUGHNESS, "J/m²"),
            (
                "material.skin_toughness",
                m.skin_toughness,
                TOUGHNESS,
                "J/m²",
            ),
            (
                "material.skin_thickness",
                m.skin_thickness,
                SKIN_THICKNESS_MM,
                "mm",
            ),
            ("material.friction", m.friction, FRICTION, ""),
            ("material.skin_friction", m.skin_friction, FRICTION, ""),
            ("material.poisson", m.poisson, POISSON, ""),
            ("material.crispness", m.crispness, CRISPNESS, ""),
            ("material.loss_factor", m.loss_factor, LOSS_FACTOR, ""),
            (
                "material.skin_roughness",
                m.skin_roughness,
                SKIN_ROUGHNESS,
                "",
            ),
        ];
        let optional = [
            (
                "material.rind_toughness",
                m.rind_toughness,
                TOUGHNESS,
                "J/m²",
            ),
            ("material.hollow_wall", m.hollow_wall, HOLLOW_WALL_MM, "mm"),
            (
                "material.stone_diameter",
                m.stone_diameter,
                STONE_DIAMETER_MM,
                "mm",
            ),
            (
                "material.skin_youngs_mpa",
                m.skin_youngs_mpa,
                YOUNGS_MPA,
                "MPa",
            ),
            (
                "material.body_stiffness",
                m.body_stiffness,
                BODY_STIFFNESS,
                "N/mm",
            ),
            ("material.texture_um", m.texture_um, TEXTURE_UM, "µm"),
        ];
        for (name, r, lim, unit) in optional {
            if let Some(r) = r {
                ranges.push((name, r, lim, unit));
            }
        }
        match &self.shape {
            Shape::Cylinder { diameter, length } => {
                ranges.push(("shape.diameter", *diameter, SIZE_MM, "mm"));
                ranges.push(("shape.length", *length, SIZE_MM, "mm"));
            }
            Shape::Cone {
                base_diameter,
                tip_diameter,
                length,
            } => {
                ranges.push(("shape.base_diameter", *base_diameter, SIZE_MM, "mm"));
                ranges.push(("shape.tip_diameter", *tip_diameter, TIP_MM, "mm"));
                ranges.push(("shape.length", *length, SIZE_MM, "mm"));
            }
            Shape::Ellipsoid {
                length,
                width,
                height,
            }
            | Shape::Block {
                length,
                width,
                height,
            } => {
                ranges.push(("shape.length", *length, SIZE_MM, "mm"));
                ranges.push(("shape.width", *width, SIZE_MM, "mm"));
                ranges.push(("shape.height", *height, SIZE_MM, "mm"));
            }
        }
        for (name, r, (min, max), unit) in ranges {
            let Range(d, lo, hi) = r;
            if !(r.is_valid() && lo >= min && hi <= max) {
                return Err(format!(
                    "{name} = ({d}, {lo}, {hi}) must be (default, min, max) with {min} <= min <= default <= max <= {max}{}",
                    if unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {unit}")
                    }
                ));
            }
        }
        for (name, v, (min, max), unit) in [
            (
                "material.membrane_tension",
                m.membrane_tension,
                MEMBRANE_TENSION,
                "N/m",
            ),
            ("dmp.phi_x", self.dmp.phi_x, PHI_CM, "cm"),
            ("dmp.phi_z", self.dmp.phi_z, PHI_CM, "cm"),
        ] {
            sous_api::input::check_range(name, v, min, max, unit)?;
        }
        if let Some(t) = &self.dmp.tuned {
            t.check()?;
        }
        Ok(())
    }
}

impl Tuning {
    /// φ before in the range of φ, every objective a finite, non-negative number of seconds, at least
    /// one seed and one episode.
    fn check(&self) -> Result<(), String> {
        use limits::PHI_CM;
        let (x, z) = self.before;
        sous_api::input::check_range("dmp.tuned.before.0", x, PHI_CM.0, PHI_CM.1, "cm")?;
        sous_api::input::check_range("dmp.tuned.before.1", z, PHI_CM.0, PHI_CM.1, "cm")?;
        let objectives = std::iter::once(("dmp.tuned.objective", self.objective)).chain(
            self.before_objective
                .map(|v| ("dmp.tuned.before_objective", v)),
        );
        for (name, v) in objectives {
            sous_api::input::check_range(name, v, 0.0, limits::SECONDS_PER_SLICE, "s")?;
        }
        if self.seeds.is_empty() || self.episodes == 0 || self.slices == 0 {
            return Err("dmp.tuned must name at least one seed, slice and episode".into());
        }
        Ok(())
    }
}

/// The documented range of every number of a food file (`docs/inputs.md` gives the reasons), as
/// `(min, max)`, inclusive, in the file's units.
pub mod limits {
    /// Length, diameter, width or height of a food (mm): a pea-sized piece to a watermelon.
    pub const SIZE_MM: (f64, f64) = (5.0, 500.0);
    /// Diameter at a cone's thin end (mm).
    pub const TIP_MM: (f64, f64) = (1.0, 500.0);
    /// Density (kg/m³): bread (≈ 200) to dense roots, with margin.
    pub const DENSITY: (f64, f64) = (50.0, 2000.0);
    /// Young's modulus (MPa): soft tofu (≈ 0.005) to frozen fruit and rind, with margin.
    pub const YOUNGS_MPA: (f64, f64) = (1e-4, 2e4);
    /// Fracture toughness (J/m²).
    pub const TOUGHNESS: (f64, f64) = (0.1, 1e5);
    /// Skin or rind thickness (mm).
    pub const SKIN_THICKNESS_MM: (f64, f64) = (0.0, 50.0);
    /// A friction coefficient.
    pub const FRICTION: (f64, f64) = (0.0, 2.0);
    /// Wall of a hollow food (mm).
    pub const HOLLOW_WALL_MM: (f64, f64) = (0.1, 250.0);
    /// Diameter of a stone (mm).
    pub const STONE_DIAMETER_MM: (f64, f64) = (1.0, 300.0);
    /// Whole-body stiffness under a knife (N/mm).
    pub const BODY_STIFFNESS: (f64, f64) = (1e-3, 1e5);
    /// Skin roughness gain.
    pub const SKIN_ROUGHNESS: (f64, f64) = (0.0, 10.0);
    /// Poisson's ratio: below the incompressible 0.5.
    pub const POISSON: (f64, f64) = (0.0, 0.499);
    /// Crispness.
    pub const CRISPNESS: (f64, f64) = (0.0, 1.0);
    /// Loss factor: some damping, at most critical-like.
    pub const LOSS_FACTOR: (f64, f64) = (1e-3, 1.0);
    /// Correlation length of a skin's surface profile (µm).
    pub const TEXTURE_UM: (f64, f64) = (0.1, 5000.0);
    /// Membrane tension of a taut skin (N/m).
    pub const MEMBRANE_TENSION: (f64, f64) = (0.0, 1e4);
    /// The slicing DMP features φ₁ˣ, φ₁ᶻ (cm): no motion up to half a 20 cm knife edge.
    pub const PHI_CM: (f64, f64) = (0.0, 10.0);
    /// Largest time per slice a tuning result may state (s): a day, the longest run.
    pub const SECONDS_PER_SLICE: f64 = 86_400.0;
}

/// A food class name, which becomes a file name (`foods/<name>.ron`): 1 to 64 lowercase letters,
/// digits and `_`.
pub fn class_name(field: &str, v: &str) -> Result<(), String> {
    if v.is_empty()
        || v.len() > 64
        || !v
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
    {
        return Err(format!(
            "{field} must be a food name of 1 to 64 lowercase letters, digits and `_`, got {v:?}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn foods_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../foods")
    }

    #[test]
    fn every_shipped_food_file_reads() {
        let mut n = 0;
        for entry in std::fs::read_dir(foods_dir()).expect("foods/") {
            let path = entry.expect("entry").path();
            if path.extension().is_some_and(|x| x == "ron") {
                let food = FoodFile::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
                let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
                assert_eq!(Some(food.name), stem);
                n += 1;
            }
        }
        assert!(n >= 20, "only {n} food files");
    }

    #[test]
    fn errors_are_located_at_file_line_and_column() {
        let path = foods_dir().join("cucumber.ron");
        let text = std::fs::read_to_string(&path).expect("cucumber");
        let bad = text.replacen("cuttable:", "cutable:", 1);
        let e = FoodFile::from_str(&bad, &path).expect_err("unknown field");
        let FoodError::Syntax { line, col, .. } = &e else {
            panic!("{e:?}");
        };
        let shown = e.to_string();
        assert!(
            shown.starts_with(&format!("{}:{line}:{col}: ", path.display())),
            "{shown}"
        );
        assert!(shown.contains("cutable"), "{shown}");
        let missing = Path::new("no/such/food.ron");
        let e = FoodFile::from_file(missing).expect_err("missing");
        assert!(
            e.to_string().starts_with("no/such/food.ron: cannot read: "),
            "{e}"
        );
    }

    #[test]
    fn out_of_range_values_are_refused_naming_them() {
        let path = foods_dir().join("cucumber.ron");
        let mut food = FoodFile::from_file(&path).expect("cucumber");
        food.material.poisson = Range::fixed(0.7);
        let e = food.validate(&path).expect_err("poisson");
        assert_eq!(
            e.to_string(),
            format!(
                "{}: material.poisson = (0.7, 0.7, 0.7) must be (default, min, max) with 0 <= min <= default <= max <= 0.499",
                path.display()
            )
        );
        food.material.poisson = Range::fixed(0.3);
        food.dmp.phi_x = f64::NAN;
        assert!(food.validate(&path).is_err());
    }

    /// A range may be written as one number, for a value that does not vary; two numbers are neither
    /// form.
    #[test]
    fn a_single_number_is_a_fixed_range() {
        let path = foods_dir().join("cucumber.ron");
        let text = std::fs::read_to_string(&path).expect("cucumber");
        let from = "poisson: (0.37, 0.34, 0.4)";
        assert!(text.contains(from));
        let fixed =
            FoodFile::from_str(&text.replacen(from, "poisson: 0.3", 1), &path).expect("fixed");
        assert_eq!(fixed.material.poisson, Range::fixed(0.3));
        let e = FoodFile::from_str(&text.replacen(from, "poisson: (0.3, 0.2)", 1), &path)
            .expect_err("two numbers");
        assert!(matches!(e, FoodError::Syntax { .. }), "{e}");
        let e = FoodFile::from_str(&text.replacen(from, "poisson: 0.6", 1), &path)
            .expect_err("out of range");
        assert!(e.to_string().contains("material.poisson"), "{e}");
    }

    /// Every number must be finite and in its documented range; RON's `NaN` and `inf` literals
    /// included. Each case names its field.
    #[test]
    fn hostile_values_are_refused_naming_the_field() {
        let path = foods_dir().join("cucumber.ron");
        let text = std::fs::read_to_string(&path).expect("cucumber");
        // Whatever value `sous tune` last wrote there: `phi_x: <number>`.
        let phi_x = text[text.find("phi_x: ").expect("phi_x")..]
            .split(',')
            .next()
            .unwrap_or_default()
            .to_string();
        for (from, to, says) in [
            (
                "diameter: (42, 35, 50)",
                "diameter: (0, 0, 0)",
                "shape.diameter",
            ),
            (
                "length: (200, 180, 230)",
                "length: (20000, 18000, 23000)",
                "shape.length",
            ),
            (
                "density: (950, 940, 1100)",
                "density: (NaN, 940, 1100)",
                "material.density",
            ),
            (
                "youngs_mpa: (2.5, 1.75, 3.57)",
                "youngs_mpa: (2.5, 1.75, inf)",
                "material.youngs_mpa",
            ),
            (
                "skin_roughness: (0.15, 0.112, 0.188)",
                "skin_roughness: NaN",
                "material.skin_roughness",
            ),
            (
                "crispness: (0.6, 0.45, 0.75)",
                "crispness: (0.6, 0.45, 0.75), membrane_tension: inf",
                "material.membrane_tension",
            ),
            (
                "loss_factor: (0.1, 0.075, 0.125)",
                "loss_factor: -inf",
                "loss_factor",
            ),
            (phi_x.as_str(), "phi_x: 1e300", "dmp.phi_x"),
            (
                "name: \"cucumber\"",
                "name: \"../../etc/passwd\"",
                "name must be a food name",
            ),
        ] {
            assert!(text.contains(from), "{from}");
            let bad = text.replacen(from, to, 1);
            let e = FoodFile::from_str(&bad, &path).expect_err(to);
            assert!(
                matches!(e, FoodError::Invalid { .. }) && e.to_string().contains(says),
                "{to}: {e}"
            );
        }
    }
}
