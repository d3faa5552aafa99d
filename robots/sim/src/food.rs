//! Food files (`foods/*.ron`) and the food instance an episode draws from them by seed.
//!
//! A food file holds the simulator material (each value a default and a range to draw from, with its
//! source), the shape and size, and the slicing DMP parameters φ₁ˣ, φ₁ᶻ. The instance fixes one draw;
//! its geometry is a prism along world x whose cross-section at each x is an ellipse or a rectangle
//! (optionally hollow), so that a cut-off slice leaves the food shorter and a slice near the end of a
//! round food is small.

use crate::setup::{Mode, SimError};
use rand::Rng;
use std::path::{Path, PathBuf};

/// The food file format lives in `sous-food`, which the slicing skill reads too; these are its types
/// under the names the simulator has always used.
pub use sous_food::{DmpParams, FoodError, FoodFile as FoodSpec, Fracture, Material, Range, Shape};

/// Drawing a value of a food file's [`Range`] for one episode.
pub trait DrawRange {
    /// Draws log-uniformly in `[min, max]` around the default (uniform when min ≤ 0).
    fn draw(&self, rng: &mut impl Rng) -> f64;
}

impl DrawRange for Range {
    fn draw(&self, rng: &mut impl Rng) -> f64 {
        let Range(_, lo, hi) = *self;
        if hi <= lo {
            return self.0;
        }
        let u: f64 = rng.random();
        if lo > 0.0 {
            (lo.ln() + u * (hi.ln() - lo.ln())).exp()
        } else {
            lo + u * (hi - lo)
        }
    }
}

impl From<FoodError> for SimError {
    fn from(e: FoodError) -> SimError {
        match e {
            FoodError::Io { path, message } => SimError::Io { path, message },
            FoodError::Syntax {
                path,
                line,
                col,
                message,
            } => SimError::Syntax {
                path,
                line,
                col,
                message,
            },
            FoodError::Invalid { path, message } => SimError::Invalid { path, message },
        }
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The food folder: finds food files by class name.
#[derive(Debug, Clone)]
pub struct FoodLibrary {
    dir: PathBuf,
}

impl FoodLibrary {
    /// The food folder at `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> FoodLibrary {
        FoodLibrary { dir: dir.into() }
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Every class name there is, sorted.
    pub fn names(&self) -> Result<Vec<String>, SimError> {
        let rd = std::fs::read_dir(&self.dir).map_err(|e| SimError::Io {
            path: self.dir.clone(),
            message: e.to_string(),
        })?;
        let mut names: Vec<String> = rd
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "ron"))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .collect();
        names.sort();
        Ok(names)
    }

    /// Loads the food called `name`.
    pub fn load(&self, name: &str) -> Result<FoodSpec, SimError> {
        // The name becomes a file name: a plain class name, never a path out of the folder.
        sous_food::class_name("the food", name).map_err(|message| SimError::Invalid {
            path: self.dir.clone(),
            message,
        })?;
        let path = self.dir.join(format!("{name}.ron"));
        if !path.is_file() {
            let names = self.names().unwrap_or_default();
            let close = names
                .iter()
                .map(|n| (edit_distance(n, name), n))
                .filter(|(d, _)| *d <= 3)
                .min_by_key(|(d, _)| *d)
                .map(|(_, n)| n);
            let hint = match close {
                Some(n) => format!("; did you mean `{n}`?"),
                None => format!("; foods: {}", names.join(", ")),
            };
            return Err(SimError::UnknownFood {
                name: name.to_string(),
                dir: self.dir.clone(),
                hint,
            });
        }
        let spec = FoodSpec::from_file(&path)?;
        if spec.name != name {
            return Err(SimError::Invalid {
                path,
                message: format!("the file's name field is `{}`, not `{name}`", spec.name),
            });
        }
        Ok(spec)
    }
}

/// The cross-section of the food at one x: an ellipse or a rectangle, maybe hollow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Height of the centre above the board top (m).
    pub zc: f64,
    /// Half width (m).
    pub half_w: f64,
    /// Half height (m).
    pub half_h: f64,
    /// Rectangular (block) rather than elliptical.
    pub rect: bool,
    /// Wall thickness when hollow (m).
    pub wall: Option<f64>,
}

impl Section {
    /// Height of the top above the board (m).
    pub fn top(&self) -> f64 {
        self.zc + self.half_h
    }

    /// Full height of the section (m).
    pub fn height(&self) -> f64 {
        2.0 * self.half_h
    }

    fn chord_solid(half_w: f64, half_h: f64, rect: bool, depth: f64) -> f64 {
        if depth <= 0.0 || depth >= 2.0 * half_h || half_h <= 0.0 {
            return 0.0;
        }
        if rect {
            return 2.0 * half_w;
        }
        let u = (half_h - depth) / half_h;
        2.0 * half_w * (1.0 - u * u).max(0.0).sqrt()
    }

    /// Length of food under the edge at `depth` below the top (m): the chord, minus the cavity.
    pub fn chord(&self, depth: f64) -> f64 {
        let outer = Self::chord_solid(self.half_w, self.half_h, self.rect, depth);
        match self.wall {
            Some(w) if self.half_h > w && self.half_w > w => {
                outer - Self::chord_solid(self.half_w - w, self.half_h - w, self.rect, depth - w)
            }
            _ => outer,
        }
    }

    /// Largest width of the section (m).
    pub fn width(&self) -> f64 {
        2.0 * self.half_w
    }
}

/// One drawn food: its material numbers in SI units and its geometry on the board.
#[derive(Debug, Clone, PartialEq)]
pub struct FoodInstance {
    /// Class name.
    pub name: String,
    /// Whether the class is cuttable.
    pub cuttable: bool,
    /// Density (kg/m³).
    pub density: f64,
    /// Effective modulus E* = E/(1−ν²) (Pa).
    pub e_star: f64,
    /// Effective modulus of the skin or rind (Pa), which the knife meets first.
    pub e_star_skin: f64,
    /// Flesh toughness (J/m²).
    pub toughness: f64,
    /// Skin toughness (J/m²).
    pub skin_toughness: f64,
    /// Skin thickness (m).
    pub skin_thickness: f64,
    /// Rind toughness (J/m²).
    pub rind_toughness: f64,
    /// Blade–flesh friction.
    pub friction: f64,
    /// Knife-on-skin friction.
    pub skin_friction: f64,
    /// Density-normalised flesh modulus √(E/ρ) (m/s), the bar wave speed that sets the body modes.
    pub bar_speed: f64,
    /// Crispness 0–1.
    pub crispness: f64,
    /// Loss factor.
    pub loss_factor: f64,
    /// Skin roughness gain.
    pub skin_roughness: f64,
    /// How the food breaks (its fracture sound).
    pub fracture: Fracture,
    /// Correlation length of the skin's surface profile (m).
    pub texture: f64,
    /// Yaw of the food's axis from world x (rad): a cut across x meets a wider section (see
    /// `yaw_widening`).
    pub yaw: f64,
    /// Membrane tension (N/m).
    pub membrane_tension: f64,
    /// Stone radius (m), if any.
    pub stone_radius: Option<f64>,
    /// Whole-body stiffness override (N/m).
    pub body_k: Option<f64>,
    /// The shape with sizes drawn (m).
    shape: DrawnShape,
    /// Wall thickness (m) when hollow.
    wall: Option<f64>,
    /// World y of the food's axis.
    pub y: f64,
    /// World x of the original centre.
    pub x_center: f64,
    /// Original length (m).
    pub length: f64,
    /// Current extent along world x: the left end stays, the right (cut) end moves left with each slice.
    pub x_min: f64,
    /// Current cut end (m).
    pub x_max: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum DrawnShape {
    Cylinder { r: f64 },
    Cone { r0: f64, r1: f64 },
    Ellipsoid { a: f64, b: f64, c: f64 },
    Block { w: f64, h: f64 },
}

impl FoodInstance {
    /// Draws an instance of `spec` centred at world (x, y).
    pub fn draw(spec: &FoodSpec, center: [f64; 2], rng: &mut impl Rng) -> FoodInstance {
        let mm = 1e-3;
        let m = &spec.material;
        let (shape, length) = match &spec.shape {
            Shape::Cylinder { diameter, length } => (
                DrawnShape::Cylinder {
                    r: diameter.draw(rng) * mm / 2.0,
                },
                length.draw(rng) * mm,
            ),
            Shape::Cone {
                base_diameter,
                tip_diameter,
                length,
            } => {
                let r0 = base_diameter.draw(rng) * mm / 2.0;
                let r1 = (tip_diameter.draw(rng) * mm / 2.0).min(r0);
                (DrawnShape::Cone { r0, r1 }, length.draw(rng) * mm)
            }
            Shape::Ellipsoid {
                length,
                width,
                height,
            } => {
                let l = length.draw(rng) * mm;
                (
                    DrawnShape::Ellipsoid {
                        a: l / 2.0,
                        b: width.draw(rng) * mm / 2.0,
                        c: height.draw(rng) * mm / 2.0,
                    },
                    l,
                )
            }
            Shape::Block {
                length,
                width,
                height,
            } => (
                DrawnShape::Block {
                    w: width.draw(rng) * mm / 2.0,
                    h: height.draw(rng) * mm,
                },
                length.draw(rng) * mm,
            ),
        };
        let e = m.youngs_mpa.draw(rng) * 1e6;
        let toughness = m.toughness.draw(rng);
        let poisson = m.poisson.draw(rng);
        let density = m.density.draw(rng);
        FoodInstance {
            name: spec.name.clone(),
            cuttable: spec.cuttable,
            density,
            e_star: e / (1.0 - poisson * poisson),
            e_star_skin: m.skin_youngs_mpa.map_or(e, |r| r.draw(rng) * 1e6)
                / (1.0 - poisson * poisson),
            bar_speed: (e / density).sqrt(),
            toughness,
            skin_toughness: m.skin_toughness.draw(rng),
            skin_thickness: m.skin_thickness.draw(rng) * mm,
            rind_toughness: m.rind_toughness.map_or(toughness, |r| r.draw(rng)),
            friction: m.friction.draw(rng),
            skin_friction: m.skin_friction.draw(rng),
            crispness: m.crispness.draw(rng).clamp(0.0, 1.0),
            loss_factor: m.loss_factor.draw(rng),
            skin_roughness: m.skin_roughness.draw(rng),
            fracture: m.fracture.unwrap_or(if m.crispness.0 >= 0.5 {
                Fracture::Crisp
            } else {
                Fracture::Soft
            }),
            texture: m.texture_um.map_or(5.0, |r| r.draw(rng)) * 1e-6,
            yaw: 0.0,
            membrane_tension: m.membrane_tension,
            stone_radius: m.stone_diameter.map(|r| r.draw(rng) * mm / 2.0),
            body_k: m.body_stiffness.map(|r| r.draw(rng) * 1e3),
            shape,
            wall: m.hollow_wall.map(|r| r.draw(rng) * mm),
            y: center[1],
            x_center: center[0],
            length,
            x_min: center[0] - length / 2.0,
            x_max: center[0] + length / 2.0,
        }
    }

    /// The cross-section at world x, if x lies within the food's current extent.
    pub fn section(&self, x: f64) -> Option<Section> {
        if x < self.x_min || x > self.x_max {
            return None;
        }
        let u = x - self.x_center;
        let (zc, half_w, half_h, rect) = match self.shape {
            DrawnShape::Cylinder { r } => (r, r, r, false),
            DrawnShape::Cone { r0, r1 } => {
                let s = ((u + self.length / 2.0) / self.length).clamp(0.0, 1.0);
                let r = r0 + (r1 - r0) * s;
                (r, r, r, false)
            }
            DrawnShape::Ellipsoid { a, b, c } => {
                let f = (1.0 - (u / a).powi(2)).max(0.0).sqrt();
                (c, b * f, c * f, false)
            }
            DrawnShape::Block { w, h } => (h / 2.0, w, h / 2.0, true),
        };
        if half_h <= 1e-5 {
            return None;
        }
        Some(Section {
            zc,
            half_w: half_w * self.yaw_widening(),
            half_h,
            rect,
            wall: self.wall,
        })
    }

    /// How much wider a cut across world x finds the food for its yaw: 1/cos for a prism (a
    /// cylinder, cone or block cut obliquely), the width of the turned ellipse through its centre
    /// for an ellipsoid (none for a sphere).
    fn yaw_widening(&self) -> f64 {
        let (s, c) = self.yaw.sin_cos();
        match self.shape {
            DrawnShape::Ellipsoid { a, b, .. } => {
                1.0 / (b * ((s / a).powi(2) + (c / b).powi(2)).sqrt()).max(1e-9)
            }
            _ => 1.0 / c.max(0.5),
        }
    }

    /// Slope of the top along x at world x (dz/dx), by central difference.
    pub fn top_slope(&self, x: f64) -> f64 {
        let h = 5e-4;
        match (self.section(x - h), self.section(x + h)) {
            (Some(a), Some(b)) => (b.top() - a.top()) / (2.0 * h),
            (Some(a), None) => -a.top() / h,
            (None, Some(b)) => b.top() / h,
            (None, None) => 0.0,
        }
    }

    /// Largest height (m) anywhere along the food.
    pub fn max_height(&self) -> f64 {
        match self.shape {
            DrawnShape::Cylinder { r } => 2.0 * r,
            DrawnShape::Cone { r0, r1 } => 2.0 * r0.max(r1),
            DrawnShape::Ellipsoid { c, .. } => 2.0 * c,
            DrawnShape::Block { h, .. } => h,
        }
    }

    /// Body stiffness against a knife pressing down (N/m): the food squashing on the board under a
    /// line load across its width, in series with the edge's own indentation.
    pub fn body_stiffness(&self, sec: &Section) -> f64 {
        // [est] 0.05·E*·width gives the reference's hit ramps: about 0.2 N/mm for tofu, 1–2 N/mm for a
        // ripe tomato, 5–10 N/mm for a cucumber, tens of N/mm for hard foods; spongy peels override it.
        self.body_k
            .unwrap_or(0.05 * self.e_star_skin * sec.width().max(0.005))
    }

    /// The body's lowest vibration modes, for the sound (`reference/cutting-physics.md` §3.1): a solid
    /// body's first spheroidal modes from its radius a and bar speed c = √(E/ρ) (a sphere's n = 2,
    /// 3, 4 modes at ω·a/c ≈ 1.64, 2.4, 3.1 for ν ≈ 0.3), a long body's first two free–free bending
    /// modes (22.4 and 61.7·c·r_g/L², r_g = a/2), a hollow one's shell modes below its ring frequency
    /// c/(2π·a), all damped by the loss factor (ζ = η/2, the hollow ones less) and quieter for a
    /// heavier food.
    pub fn body_modes(&self) -> Vec<Mode> {
        use std::f64::consts::PI;
        let (a, long) = match self.shape {
            DrawnShape::Cylinder { r } => (r, self.length),
            DrawnShape::Cone { r0, r1 } => (0.5 * (r0 + r1), self.length),
            DrawnShape::Ellipsoid { a, b, c } => ((b * c).sqrt(), 2.0 * a),
            DrawnShape::Block { w, h } => (w.min(h / 2.0), self.length),
        };
        let a = a.max(0.005);
        let c = self.bar_speed;
        let zeta = (0.5 * self.loss_factor).clamp(0.005, 0.5);
        // A kilogram of watermelon moves less under the same impulse than an 80 g jalapeño.
        let mass_gain = (0.1 / self.mass().max(1e-3)).sqrt().clamp(0.3, 3.0);
        let mode = |hz: f64, zeta: f64, gain: f64| Mode {
            hz: hz.clamp(20.0, 8000.0),
            zeta,
            gain: gain * mass_gain,
        };
        let mut modes = Vec::new();
        if let Some(t) = self.wall {
            // [est] A shell's flexural modes lie below its ring frequency and rise with the wall's
            // thickness; these place the lowest of a thin pepper's near 0.4 of it (a thin ring's
            // n = 2 mode is nearer 0.12: the shell's curvature in two directions stiffens it).
            // The plate wave speed √(E*/ρ), E* = E/(1 − ν²), sets the ring frequency.
            let ring = (self.e_star / self.density).sqrt() / (2.0 * PI * a);
            let thin = (t / a).sqrt();
            for (k, g) in [(0.45, 1.2), (0.7, 0.9), (0.95, 0.6)] {
                modes.push(mode(ring * k * (0.5 + thin), 0.7 * zeta, g));
            }
        } else {
            let f1 = 1.64 * c / (2.0 * PI * a);
            for (k, g) in [(1.0, 1.0), (1.46, 0.7), (1.89, 0.5)] {
                modes.push(mode(f1 * k, zeta, g));
            }
        }
        if long > 3.0 * a {
            let fb = c * (a / 2.0) / (2.0 * PI * long * long);
            for (k, g) in [(22.4, 0.6), (61.7, 0.4)] {
                modes.push(mode(fb * k, zeta, g));
            }
        }
        modes
    }

    /// Mass of what is left (kg), from the density and the drawn shape.
    pub fn mass(&self) -> f64 {
        use std::f64::consts::PI;
        let l = self.remaining();
        let full = match self.shape {
            DrawnShape::Cylinder { r } => PI * r * r * l,
            DrawnShape::Cone { r0, r1 } => PI * l * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0,
            DrawnShape::Ellipsoid { a, b, c } => {
                4.0 / 3.0 * PI * a * b * c * (l / (2.0 * a)).min(1.0)
            }
            DrawnShape::Block { w, h } => l * 2.0 * w * h,
        };
        let hollow = match (
            self.wall,
            self.section(self.x_center.clamp(self.x_min, self.x_max)),
        ) {
            (Some(t), Some(sec)) => (2.0 * t / sec.half_w.max(t)).min(1.0),
            _ => 1.0,
        };
        self.density * full * hollow
    }

    /// Moves the whole food along x (it slid on the board).
    pub fn shift_x(&mut self, dx: f64) {
        self.x_min += dx;
        self.x_max += dx;
        self.x_center += dx;
    }

    /// Whether the food has any length left.
    pub fn remaining(&self) -> f64 {
        (self.x_max - self.x_min).max(0.0)
    }
}
