//! Knife, tongs, food and board in contact: the phase-based cutting model of
//! `reference/cutting-physics.md` §1.
//!
//! * Board: penalty contact `k_b·pen` with compression damping and regularised Coulomb friction.
//! * Food, before the skin breaks (phase A, "hit object"): the food squashes as a whole in series with
//!   the edge's line indentation (`k_ind·L_c·E*`), with Hunt–Crossley damping, skin friction and, on a
//!   sloped top, a sideways push that makes the knife slip when the slope exceeds the skin friction.
//! * Initiation (phase B): when `F_n/L_c ≥ BSI·R_s·g(ξ)`, `g(ξ) = 1/(1+ξ²)`, the skin pops and a crack
//!   opens at the knife's x; `L_c` is at least the chord at the skin's thickness (the crack splits the
//!   whole skin).
//! * Cutting (phase C): the crack advances whenever the edge presses its bottom harder than
//!   `R(v)·L_c·g(ξ)`; the edge drags `ξ·R·L_c/(1+ξ²)` along itself, the flanks rub with
//!   `µ·c_w·E*·tanα·L_c·depth`. A rigid stone stops the crack.
//! * When the crack reaches the bottom of the section the slice falls off: the food's cut end moves to
//!   the crack and the slice's thickness is recorded.
//! * Uncuttable foods are those whose skin needs more than the arm's force budget to open, even with
//!   the most sawing the model credits (ξ = 3): the knife stalls on top. Nothing reads the food file's
//!   `cuttable` label; the tests hold the physics to it.

use crate::arm::ContactForce;
use crate::food::FoodInstance;
use crate::setup::BoardSetup;
use nalgebra::Vector3;

/// Speed below which Coulomb friction is regularised (m/s).
const V_EPS: f64 = 2e-3;
/// Effective knife mass decoupled by the grip during an impact (kg), for contact durations.
pub const KNIFE_IMPACT_MASS: f64 = 0.15;
/// Flank clamping calibration c_w [est].
const C_W: f64 = 0.2;
/// Hunt–Crossley damping λ (s/m) [est].
const LAMBDA_HC: f64 = 30.0;
/// Friction of a food on the board [est, wet produce on wood].
const FOOD_BOARD_FRICTION: f64 = 0.5;
/// Thinnest slice (m) the edge can start: nearer the end it shaves the skin's edge and slides off.
const MIN_SLICE: f64 = 0.002;
/// Line-indentation factor k_ind [est].
const K_IND: f64 = 1.0;

/// A crack the knife has opened in the food.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crack {
    /// World x of the cut plane.
    pub x: f64,
    /// Depth below the top of the section (m).
    pub depth: f64,
}

/// What happened at the knife during one control period, for labels, the wrench and the sound.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct KnifeReport {
    /// Largest board normal force (N).
    pub board_normal: f64,
    /// Sliding speed on the board (m/s).
    pub board_slip: f64,
    /// Impact speed (m/s) of a board contact that began this period, else 0.
    pub board_impact: f64,
    /// Normal force from the food (N).
    pub food_normal: f64,
    /// Sliding speed on the food's surface (m/s), before the skin broke.
    pub food_slip: f64,
    /// Impact speed of a food contact that began this period, else 0.
    pub food_impact: f64,
    /// Force released by a skin pop this period (N), else 0.
    pub pop: f64,
    /// Crack area created per second (m²/s).
    pub crack_rate: f64,
    /// Flank friction force while in a crack (N).
    pub flank_friction: f64,
    /// Relative speed of the blade in the crack (m/s).
    pub crack_speed: f64,
    /// The blade sits in a crack.
    pub embedded: bool,
    /// The knife presses the food's end face from the side.
    pub side: bool,
    /// The crack is stopped by a stone.
    pub stone: bool,
    /// A slice came off this period.
    pub separated: bool,
    /// The knife pushed the (unheld) food along the board this period.
    pub food_moved: bool,
    /// Magnitude of the total contact force (N).
    pub total_force: f64,
    /// Total contact force on the knife (N, world), averaged over the period.
    pub force: Vector3<f64>,
    /// World (x, y) of the contact, for the board microphones.
    pub contact_xy: [f64; 2],
}

/// What happened at the tongs during one control period.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TongReport {
    /// Force pressing the food (N).
    pub press: f64,
    /// The tongs grip or press the food.
    pub holding: bool,
    /// Board contact force (N).
    pub board_normal: f64,
    /// Impact speed on the board this period.
    pub board_impact: f64,
    /// Total contact force on the tong tips (N, world), averaged over the period.
    pub force: Vector3<f64>,
}

/// The knife's geometry and sharpness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnifeGeom {
    /// Edge length (m).
    pub edge_length: f64,
    /// Spine thickness (m).
    pub spine: f64,
    /// tan of the flank half-angle.
    pub tan_alpha: f64,
    /// Blade sharpness index of this episode.
    pub bsi: f64,
}

/// The contact world: board, food and the knife's crack.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The board.
    pub board: BoardSetup,
    /// The food, if any.
    pub food: Option<FoodInstance>,
    /// The knife.
    pub knife: KnifeGeom,
    /// The open crack, if any.
    pub crack: Option<Crack>,
    /// Whether the skin under the knife has broken (the current engagement).
    ruptured: bool,
    side_mode: bool,
    board_touch: bool,
    food_touch: bool,
    /// The edge rested on the food's top (or in its crack) in the last sub-step.
    top_touch: bool,
    tong_board_touch: bool,
    /// Thickness (m) of every slice cut off so far.
    pub slices: Vec<f64>,
    /// Largest contact force magnitude so far (N).
    pub peak_force: f64,
    /// The tongs press or grip the food.
    pub food_held: bool,
    /// The knife's report of the period being stepped.
    pub knife_report: KnifeReport,
    /// The tongs' report of the period being stepped.
    pub tong_report: TongReport,
    substeps_in_period: usize,
    /// Physics sub-steps per control period.
    pub substeps: usize,
}

fn friction_damping(force: f64, speed: f64) -> f64 {
    force / speed.max(V_EPS)
}

impl Scene {
    /// A scene with `food` on `board`.
    pub fn new(
        board: BoardSetup,
        food: Option<FoodInstance>,
        knife: KnifeGeom,
        substeps: usize,
    ) -> Scene {
        Scene {
            board,
            food,
            knife,
            crack: None,
            ruptured: false,
            side_mode: false,
            board_touch: false,
            food_touch: false,
            top_touch: false,
            tong_board_touch: false,
            slices: Vec::new(),
            peak_force: 0.0,
            food_held: false,
            knife_report: KnifeReport::default(),
            tong_report: TongReport::default(),
            substeps_in_period: 0,
            substeps: substeps.max(1),
        }
    }

    /// Starts a new control period: clears the per-period reports.
    pub fn begin_period(&mut self) {
        self.knife_report = KnifeReport::default();
        self.tong_report = TongReport::default();
        self.substeps_in_period = 0;
    }

    /// Ends a control period: averages forces.
    pub fn end_period(&mut self, substeps: usize) {
        let n = substeps.max(1) as f64;
        self.knife_report.force /= n;
        self.tong_report.force /= n;
        self.knife_report.total_force = self.knife_report.force.norm();
        self.peak_force = self.peak_force.max(self.knife_report.total_force);
        self.food_held = self.tong_report.holding;
    }

    fn on_board(&self, x: f64, y: f64) -> bool {
        let b = &self.board;
        (x - b.center[0]).abs() <= b.size[0] / 2.0 && (y - b.center[1]).abs() <= b.size[1] / 2.0
    }

    fn board_contact(
        &self,
        z_low: f64,
        x: f64,
        y: f64,
        v: &Vector3<f64>,
        mass: f64,
    ) -> Option<ContactForce> {
        let pen = self.board.top() - z_low;
        if pen <= 0.0 || !self.on_board(x, y) {
            return None;
        }
        let k = self.board.stiffness;
        let fn_ = k * pen;
        let mut cf = ContactForce {
            force: Vector3::new(0.0, 0.0, fn_),
            damping: Vector3::zeros(),
        };
        if v.z < 0.0 {
            cf.damping.z = 2.0 * self.board.damping_ratio * (k * mass).sqrt();
        }
        let slip = (v.x * v.x + v.y * v.y).sqrt();
        // Stick–slip: a higher coefficient below the regularisation speed.
        let mu = if slip < V_EPS {
            1.2 * self.board.friction
        } else {
            self.board.friction
        };
        let c = friction_damping(mu * fn_, slip);
        cf.damping.x += c;
        cf.damping.y += c;
        Some(cf)
    }

    /// Contact on the knife at edge centre `p`, velocity `v`, edge direction `edge` (unit, world) over a
    /// sub-step `h`.
    pub fn knife_contact(
        &mut self,
        p: Vector3<f64>,
        v: Vector3<f64>,
        h: f64,
        edge: Vector3<f64>,
        mass: f64,
    ) -> ContactForce {
        self.substeps_in_period += 1;
        let mut out = ContactForce::default();
        // Board, at the lowest point of the edge.
        let z_low = p.z - edge.z.abs() * self.knife.edge_length / 2.0;
        let mut board_now = false;
        if let Some(c) = self.board_contact(z_low, p.x, p.y, &v, mass) {
            board_now = true;
            if !self.board_touch {
                self.knife_report.board_impact = self.knife_report.board_impact.max(-v.z);
            }
            let r = &mut self.knife_report;
            r.board_normal = r.board_normal.max(c.force.z);
            r.board_slip = (v.x * v.x + v.y * v.y).sqrt();
            r.contact_xy = [p.x, p.y];
            out.force += c.force;
            out.damping += c.damping;
            // The friction force as the implicit integration will apply it, for the wrench.
            let fr = -c.damping.component_mul(&v);
            r.force += c.force + Vector3::new(fr.x, fr.y, fr.z.min(0.0));
        }
        self.board_touch = board_now;
        let food_force = self.food_contact(p, v, h, edge);
        if let Some(c) = food_force {
            out.force += c.force;
            out.damping += c.damping;
            let fr = -c.damping.component_mul(&v);
            self.knife_report.force += c.force + fr;
        }
        out
    }

    fn food_contact(
        &mut self,
        p: Vector3<f64>,
        v: Vector3<f64>,
        h: f64,
        edge: Vector3<f64>,
    ) -> Option<ContactForce> {
        // Every early return below leaves the top contact off; the end of the function sets it.
        let was_on_top = std::mem::take(&mut self.top_touch);
        let Some(food) = self.food.as_ref() else {
            self.food_touch = false;
            return None;
        };
        let top_board = self.board.top();
        let knife = self.knife;
        // Overlap of the edge with the food's width.
        let half_edge_y = (knife.edge_length / 2.0 * edge.y.abs()).max(1e-4);
        let end_sec = food.section((food.x_max - 1e-4).max(food.x_min));
        // Side contact: the blade beside the cut end, below the top, pushed towards −x.
        if let Some(es) = end_sec {
            let below = p.z < top_board + es.top();
            let near = p.x > food.x_max - 0.001 && p.x < food.x_max + 0.02;
            let y_overlap = (p.y - food.y).abs() < half_edge_y + es.half_w;
            // Sticky: once the blade rests against the end face it stays a face contact until it is
            // lifted above the food or moved clear of it.
            if below
                && y_overlap
                && (self.side_mode || (near && p.x > food.x_max))
                && self.crack.is_none_or(|c| (c.x - p.x).abs() > 0.002)
            {
                self.side_mode = true;
            } else if !below || p.x >= food.x_max + 0.02 || !y_overlap {
                self.side_mode = false;
            }
        } else {
            self.side_mode = false;
        }
        // A knife that meets the food well below its top without a crack there came from the side.
        if !self.side_mode
            && self.crack.is_none()
            && !self.food_touch
            && let Some(sec) = food.section(p.x)
            && top_board + sec.top() - p.z > 0.005
            && p.x > food.x_max - 0.003
        {
            self.side_mode = true;
        }
        if self.side_mode {
            let es = end_sec?;
            let pen = food.x_max - p.x;
            if pen <= 0.0 {
                self.food_touch = false;
                return None;
            }
            let k = 0.1 * food.e_star_skin * es.height();
            let mut fx = k * pen;
            let mut slid = false;
            // A food nobody holds slides away once the push beats its friction on the board.
            let f_slide = FOOD_BOARD_FRICTION * food.mass() * 9.81;
            if !self.food_held && fx > f_slide {
                let shift = (fx - f_slide) / k;
                fx = f_slide;
                slid = true;
                if let Some(f) = self.food.as_mut() {
                    f.shift_x(-shift);
                }
            }
            let food = self.food.as_ref()?;
            if slid {
                self.knife_report.food_moved = true;
            }
            if !self.food_touch {
                self.knife_report.food_impact = self.knife_report.food_impact.max(-v.x);
            }
            self.food_touch = true;
            let r = &mut self.knife_report;
            r.side = true;
            r.food_normal = r.food_normal.max(fx);
            r.contact_xy = [food.x_max, food.y];
            let slip = (v.y * v.y + v.z * v.z).sqrt();
            r.food_slip = slip;
            let c = friction_damping(food.skin_friction * fx, slip);
            let mut cf = ContactForce {
                force: Vector3::new(fx, 0.0, 0.0),
                damping: Vector3::new(0.0, c, c),
            };
            if v.x < 0.0 {
                cf.damping.x = fx * LAMBDA_HC;
            }
            return Some(cf);
        }
        let Some(sec) = food
            .section(p.x)
            // The last millimetre belongs to the end face for a knife arriving there, but a knife
            // already resting on the top keeps it until it slides off the end: dropping the top under
            // a resting edge would let it sink into the food and meet it again as a strike.
            .filter(|_| {
                p.x < food.x_max - 0.001 || self.crack.is_some() || (was_on_top && p.x < food.x_max)
            })
        else {
            self.food_touch = false;
            if self.crack.is_some_and(|c| (c.x - p.x).abs() > 0.002) {
                self.crack = None;
            }
            return None;
        };
        let y_overlap = (half_edge_y + sec.half_w - (p.y - food.y).abs()).min(2.0 * sec.half_w);
        let d = top_board + sec.top() - p.z;
        // A crack stays the knife's own while the blade is within 2 mm of it.
        if let Some(c) = self.crack
            && (c.x - p.x).abs() > 0.002
        {
            self.crack = None;
            self.ruptured = false;
        }
        if d <= 0.0 || y_overlap <= 0.0 {
            if self.crack.is_none() {
                self.ruptured = false;
            }
            self.food_touch = false;
            return None;
        }
        // A food squashed flat under the edge is cut through, however soft.
        if d >= sec.height() - 2e-4
            && self.ruptured
            && let Some(c) = self.crack.as_mut()
        {
            c.depth = c.depth.max(sec.height());
        }
        let c_depth = self.crack.map_or(0.0, |c| c.depth);
        let lc = sec
            .chord(d.min(sec.height() - 1e-6))
            .min(y_overlap)
            .max(0.0);
        let e = d - c_depth;
        let mut cf = ContactForce::default();
        let mut touching = false;
        let v_down = -v.z;
        let v_edge = v.dot(&edge).abs();
        // Friction limits what slicing gains at high ξ (Atkins 2004): ξ is capped at 3 (Q = 0.1·R·t).
        let xi = (v_edge / v_down.max(1e-3)).min(3.0);
        let g = 1.0 / (1.0 + xi * xi);
        let mut advanced = 0.0;
        if e > 0.0 && lc > 0.0 {
            touching = true;
            let k_body = food.body_stiffness(&sec);
            // Before the skin breaks the edge indents the skin or rind; after, the flesh under the crack.
            let e_local = if self.ruptured {
                food.e_star
            } else {
                food.e_star_skin
            };
            let k_local = (K_IND * lc * e_local).max(1.0);
            let k_eff = 1.0 / (1.0 / k_body + 1.0 / k_local);
            let mut f_el = k_eff * e;
            if !self.ruptured {
                f_el += 2.0 * std::f64::consts::PI * food.membrane_tension * e;
                // The crack that opens the skin runs through the skin's whole thickness, so it is at
                // least as long as the chord at that depth: a hard rind barely indented by the edge
                // still has to be split along that length. Whether a food can be cut at all follows
                // from this (its skin toughness against the force the arm can give), not from a label.
                let lc_init = lc.max(
                    sec.chord(food.skin_thickness.min(sec.height() - 1e-6))
                        .min(y_overlap),
                );
                let threshold = knife.bsi * food.skin_toughness * lc_init * g;
                // An edge within a sliver of the food's end shaves the skin's edge and slides off
                // it; it cannot open a crack there (a sliver of rind is not a slice).
                let over_food = food.x_max - p.x >= food.skin_thickness.min(MIN_SLICE);
                if f_el >= threshold && over_food {
                    self.ruptured = true;
                    self.crack = Some(Crack {
                        x: p.x,
                        depth: c_depth,
                    });
                    self.knife_report.pop = self.knife_report.pop.max(f_el);
                }
            }
            if self.ruptured {
                let depth = self.crack.map_or(0.0, |c| c.depth);
                let r0 = if depth < food.skin_thickness {
                    food.rind_toughness
                } else {
                    food.toughness
                };
                let speed = v.norm();
                let r = r0 * (speed / 0.01).max(1e-3).powf(0.1).clamp(0.6, 1.6);
                let mut f_req = r * lc * g;
                if let Some(rs) = food.stone_radius {
                    let front = sec.top() - depth;
                    if (p.x - food.x_center).abs() < rs && front <= sec.zc + rs {
                        f_req = f64::INFINITY;
                        self.knife_report.stone = true;
                    }
                }
                if f_el > f_req {
                    let e_new = f_req / k_eff;
                    let new_depth = (d - e_new).max(depth);
                    advanced = new_depth - depth;
                    if let Some(c) = self.crack.as_mut() {
                        c.depth = new_depth;
                    }
                    f_el = f_req;
                    // The edge drags along itself while it cuts (slice–push, Atkins 2004).
                    let f_l = xi * r * lc * g;
                    cf.damping.x += friction_damping(f_l * edge.x.abs(), v_edge);
                    cf.damping.y += friction_damping(f_l * edge.y.abs(), v_edge);
                }
            } else {
                // Skin friction and the sideways push of a sloped top (slip on tough sloped skin).
                // The reaction is normal to the top, n ∝ (−s, 0, 1): its x part is bounded by F.
                let slope = food.top_slope(p.x);
                cf.force.x += -f_el * slope / (1.0 + slope * slope).sqrt();
                let slip = (v.x * v.x + v.y * v.y).sqrt();
                let c = friction_damping(food.skin_friction * f_el, slip);
                cf.damping.x += c;
                cf.damping.y += c;
                self.knife_report.food_slip = slip;
            }
            cf.force.z += f_el;
            if v.z < 0.0 {
                cf.damping.z += f_el * LAMBDA_HC;
            }
            if !self.food_touch {
                self.knife_report.food_impact = self.knife_report.food_impact.max(v_down);
            }
            let r = &mut self.knife_report;
            r.food_normal = r.food_normal.max(f_el);
        }
        // In a crack: flank friction and the crack walls holding the blade in its plane.
        if let Some(c) = self.crack {
            let depth = c.depth.min(d);
            if depth > 0.0 {
                touching = true;
                let lc_mid = sec.chord(depth / 2.0).min(y_overlap).max(0.0);
                let n_clamp = C_W * food.e_star * knife.tan_alpha * lc_mid * depth;
                let f_fric = food.friction * n_clamp;
                let rel = (v.y * v.y + v.z * v.z).sqrt();
                let cd = friction_damping(f_fric, rel);
                cf.damping.y += cd;
                cf.damping.z += cd;
                let k_wall = 0.5 * food.e_star * depth;
                cf.force.x += -k_wall * (p.x - c.x);
                cf.damping.x += 2.0 * (k_wall * 1.5).sqrt();
                let r = &mut self.knife_report;
                r.embedded = true;
                r.flank_friction = r.flank_friction.max(f_fric);
                r.crack_speed = rel;
                r.crack_rate += lc * advanced / h / self.substeps as f64;
            }
        }
        self.food_touch = touching;
        self.top_touch = touching;
        if touching {
            self.knife_report.contact_xy = [p.x, food.y];
        }
        // Separation: the crack reached the bottom of the section.
        if let Some(c) = self.crack
            && let Some(food) = self.food.as_mut()
            && let Some(sc) = food.section(c.x)
            && c.depth >= sc.height() - 1e-4
        {
            let thickness = food.x_max - c.x;
            self.slices.push(thickness);
            // The blade stays in the kerf, just clear of the new end face.
            food.x_max = c.x - 2e-4;
            if food.remaining() < 0.003 {
                food.x_max = food.x_min;
            }
            self.crack = None;
            self.ruptured = false;
            // The edge is in the kerf now, beside the new end face, not on a top.
            self.top_touch = false;
            self.knife_report.separated = true;
        }
        if touching { Some(cf) } else { None }
    }

    /// Contact on the tong tips at `p` moving at `v`; `grip_width` is the jaws' opening.
    pub fn tong_contact(&mut self, p: Vector3<f64>, v: Vector3<f64>, mass: f64) -> ContactForce {
        let mut out = ContactForce::default();
        let mut board_now = false;
        if let Some(c) = self.board_contact(p.z, p.x, p.y, &v, mass) {
            board_now = true;
            if !self.tong_board_touch {
                self.tong_report.board_impact = self.tong_report.board_impact.max(-v.z);
            }
            self.tong_report.board_normal = self.tong_report.board_normal.max(c.force.z);
            out.force += c.force;
            out.damping += c.damping;
            self.tong_report.force += c.force - c.damping.component_mul(&v);
        }
        self.tong_board_touch = board_now;
        if let Some(food) = self.food.as_ref()
            && let Some(sec) = food.section(p.x)
            && (p.y - food.y).abs() < sec.half_w + 0.01
        {
            let d = self.board.top() + sec.top() - p.z;
            if d > 0.0 {
                let k = food.body_stiffness(&sec);
                let fz = k * d;
                let mut c = ContactForce {
                    force: Vector3::new(0.0, 0.0, fz),
                    damping: Vector3::zeros(),
                };
                if v.z < 0.0 {
                    c.damping.z = fz * LAMBDA_HC;
                }
                let slip = (v.x * v.x + v.y * v.y).sqrt();
                let cd = friction_damping(food.skin_friction * 2.0 * fz, slip);
                c.damping.x = cd;
                c.damping.y = cd;
                self.tong_report.press = self.tong_report.press.max(fz);
                if fz > 1.0 {
                    self.tong_report.holding = true;
                }
                out.force += c.force;
                out.damping += c.damping;
                self.tong_report.force += c.force - c.damping.component_mul(&v);
            }
        }
        out
    }
}
