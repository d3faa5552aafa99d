//! Hand-guided demonstrations: the arm in guiding mode, its tool's path cut into strokes where the
//! person moving it pauses.

use nalgebra::{Isometry3, Vector3};
use sous_api::{DemoRequest, Stroke};

/// Cuts a stream of tool poses into strokes: a stroke starts when the tool moves faster than the
/// request's `start_speed` and ends once it has moved slower than a quarter of it for
/// `still_time`; the still tail is not part of the stroke. Each stroke is resampled at the
/// request's rate, relative to its first pose, in the tool's frame there.
#[derive(Debug)]
pub struct Segmenter {
    request: DemoRequest,
    previous: Option<(f64, Vector3<f64>)>,
    /// The stroke being recorded: its start pose and samples (t since start, position).
    current: Option<(f64, Isometry3<f64>, Stroke)>,
    still_since: Option<f64>,
    /// The pose just before motion began: a stroke starts where the tool was at rest.
    rest: Option<(f64, Isometry3<f64>)>,
    strokes: Vec<Stroke>,
}

impl Segmenter {
    /// A segmenter for a request.
    pub fn new(request: DemoRequest) -> Self {
        Segmenter {
            request,
            previous: None,
            current: None,
            still_since: None,
            rest: None,
            strokes: Vec::new(),
        }
    }

    /// Feeds the tool's pose at time `t` (s); whether the request's number of strokes is complete.
    pub fn push(&mut self, t: f64, pose: &Isometry3<f64>) -> bool {
        let p = pose.translation.vector;
        let speed = match self.previous {
            Some((t0, p0)) if t > t0 => (p - p0).norm() / (t - t0),
            Some(_) => return self.done(),
            None => 0.0,
        };
        self.previous = Some((t, p));
        let moving = speed > self.request.start_speed;
        match &mut self.current {
            None => {
                if moving {
                    let (t0, start) = self.rest.unwrap_or((t, *pose));
                    let mut stroke = Stroke::default();
                    stroke.t.push(0.0);
                    stroke.xyz.push([0.0; 3]);
                    self.current = Some((t0, start, stroke));
                    self.still_since = None;
                    self.sample(t, pose);
                } else {
                    self.rest = Some((t, *pose));
                }
            }
            Some(_) => {
                if speed < self.request.start_speed / 4.0 {
                    let since = *self.still_since.get_or_insert(t);
                    if t - since >= self.request.still_time {
                        self.end();
                        self.rest = Some((t, *pose));
                        return self.done();
                    }
                } else {
                    self.still_since = None;
                }
                self.sample(t, pose);
            }
        }
        self.done()
    }

    fn sample(&mut self, t: f64, pose: &Isometry3<f64>) {
        let step = 1.0 / self.request.rate;
        if let Some((t0, start, stroke)) = &mut self.current {
            let since = t - *t0;
            let last = stroke.t.last().copied().unwrap_or(0.0);
            if since - last >= step * 0.999 {
                let d =
                    start.rotation.inverse() * (pose.translation.vector - start.translation.vector);
                stroke.t.push(since);
                stroke.xyz.push([d.x, d.y, d.z]);
            }
        }
    }

    /// Ends the stroke being recorded (when the recording stops mid-stroke, say); the still tail
    /// is cut off and a stroke of fewer than three samples is dropped.
    pub fn end(&mut self) {
        if let Some((t0, _, mut stroke)) = self.current.take() {
            if let Some(since) = self.still_since.take() {
                let cut = since - t0;
                while stroke.t.len() > 1 && stroke.t.last().is_some_and(|&t| t > cut) {
                    stroke.t.pop();
                    stroke.xyz.pop();
                }
            }
            if stroke.t.len() >= 3 {
                self.strokes.push(stroke);
            }
        }
    }

    fn done(&self) -> bool {
        self.strokes.len() >= self.request.strokes
    }

    /// The strokes recorded so far.
    pub fn into_strokes(mut self) -> Vec<Stroke> {
        self.end();
        self.strokes
    }
}
