//! Reference paths in the ground plane: lines, circular arcs and clothoids joined end to end, or
//! smoothed x–y points. A path is parametrised by arc length `s` from its start; beyond either
//! end it continues as a straight line along its end heading, so a driver can go on past it.
//!
//! Segments are held as a table of knots with exact pose and curvature. Between knots the
//! heading is the exact quadratic θ(s) of a clothoid (linear or constant for the other segments)
//! and the position its integral: closed form for lines and arcs, 5-point Gauss–Legendre for
//! clothoids over intervals short enough that the quadrature is exact to rounding. Point paths
//! are a polyline (positions linear between points).

use std::f64::consts::PI;

use evsim_vehicle::FieldError;
use evsim_vehicle::error::check_positive;
use serde::{Deserialize, Serialize};

/// Longest interval between knots, m: the chords that seed a projection stay within 31 µm of a
/// 1 km-radius curve and the refinement bracket stays short.
const MAX_KNOT_SPACING_M: f64 = 0.5;
/// Largest heading change between knots, rad: bounds the chord sagitta to 1/800 of the spacing
/// on tight curves and keeps the quadrature of a clothoid interval exact to rounding.
const MAX_KNOT_TURN_RAD: f64 = 0.01;
/// Most knots a path may have (about 100 MB; 1000 km of gentle road), against a typo such as
/// `length_m = 1e12`.
const MAX_KNOTS: usize = 2_000_000;
/// Half-width of the arc-length window a hinted projection searches, m. A vehicle moves a few
/// centimetres per control period, so the window only needs to follow it; a projection that
/// lands on the window's edge moves on by up to this much per call and catches up at once.
pub const HINT_WINDOW_M: f64 = 5.0;

fn default_smoothing_half_width() -> usize {
    2
}

/// `[path]` in a scenario: a start pose plus segments, or points (points come from a CSV read
/// by the caller).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathConfig {
    /// x of the path's start in the world, m (default 0); segments only.
    #[serde(default)]
    pub start_x_m: f64,
    /// y of the path's start in the world, m (default 0); segments only.
    #[serde(default)]
    pub start_y_m: f64,
    /// Heading of the path at its start, rad, counter-clockwise from +x (default 0); segments
    /// only.
    #[serde(default)]
    pub start_heading_rad: f64,
    /// Segments in order (lines, arcs, clothoids).
    #[serde(default)]
    pub segments: Vec<SegmentConfig>,
    /// A CSV file `x_m,y_m` of points, relative to the scenario (read by the caller; exclusive
    /// with segments and the start pose).
    #[serde(default)]
    pub points_file: Option<std::path::PathBuf>,
    /// Smoothing of the points: each point is replaced by the mean of itself and this many
    /// neighbours on either side (default 2), the window shrinking symmetrically near the ends
    /// so the end points stay put. 0 keeps the points as they are. Points should be roughly
    /// evenly spaced; on a circle sampled every Δφ the mean pulls the radius in by a factor
    /// 1 − w(w+1)Δφ²/6 (w the half-width).
    #[serde(default = "default_smoothing_half_width")]
    pub smoothing_half_width_points: usize,
}

/// One piece of a path, in a scenario `[[path.segments]] type = "line" | "arc" | "clothoid"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SegmentConfig {
    /// Straight line.
    Line {
        /// Length, m (> 0).
        length_m: f64,
    },
    /// Circular arc; radius positive turns left, negative right.
    Arc {
        /// Arc length, m (> 0).
        length_m: f64,
        /// Signed radius, m (non-zero): positive turns left.
        radius_m: f64,
    },
    /// Clothoid: curvature linear in arc length from curvature_start_per_m to
    /// curvature_end_per_m (positive left).
    Clothoid {
        /// Arc length, m (> 0).
        length_m: f64,
        /// Curvature at the start, 1/m (positive left).
        curvature_start_per_m: f64,
        /// Curvature at the end, 1/m (positive left).
        curvature_end_per_m: f64,
    },
}

impl SegmentConfig {
    /// Length and start and end curvature, checked; `field` is e.g. `segments[2]` (1-based, as
    /// every list in the scenario's errors).
    fn validated(&self, field: &str) -> Result<(f64, f64, f64), FieldError> {
        let (length_m, k0, k1) = match *self {
            Self::Line { length_m } => (length_m, 0.0, 0.0),
            Self::Arc { length_m, radius_m } => {
                if !(radius_m.is_finite() && radius_m != 0.0) {
                    return Err(FieldError::new(
                        format!("{field}.radius_m"),
                        radius_m,
                        "must be a finite non-zero number (positive turns left)",
                    ));
                }
                (length_m, 1.0 / radius_m, 1.0 / radius_m)
            }
            Self::Clothoid {
                length_m,
                curvature_start_per_m,
                curvature_end_per_m,
            } => {
                for (name, v) in [
                    ("curvature_start_per_m", curvature_start_per_m),
                    ("curvature_end_per_m", curvature_end_per_m),
                ] {
                    if !v.is_finite() {
                        return Err(FieldError::new(
                            format!("{field}.{name}"),
                            v,
                            "must be a finite number",
                        ));
                    }
                }
                (length_m, curvature_start_per_m, curvature_end_per_m)
            }
        };
        check_positive(&format!("{field}.length_m"), length_m)?;
        Ok((length_m, k0, k1))
    }
}

/// A point of a path with its local geometry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathSample {
    /// Arc length from the path's start, m (negative before it, beyond the length after it).
    pub s_m: f64,
    /// x in the world, m.
    pub x_m: f64,
    /// y in the world, m.
    pub y_m: f64,
    /// Direction of travel, rad, counter-clockwise from +x; continuous along the path (a full
    /// left circle ends at 2π, not 0).
    pub heading_rad: f64,
    /// Curvature, 1/m, positive turning left.
    pub curvature_per_m: f64,
}

/// The closest point of a path to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// The closest point on the path.
    pub point: PathSample,
    /// Signed lateral offset of the query point from the path, m: positive when the point is to
    /// the LEFT of the path direction.
    pub lateral_error_m: f64,
}

/// How positions are interpolated between knots.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Interpolation {
    /// Heading quadratic in s from the knot's curvature and curvature rate, position its exact
    /// integral (segments).
    Exact,
    /// Position, heading and curvature linear between knots (points).
    Linear,
}

/// A knot of the table: the pose at `s_m` and the curvature of the interval that starts there.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Knot {
    s_m: f64,
    x_m: f64,
    y_m: f64,
    heading_rad: f64,
    curvature_per_m: f64,
    /// dκ/ds over the interval to the next knot, 1/m² (0 on the last knot).
    curvature_rate_per_m2: f64,
}

impl Knot {
    fn sample(&self) -> PathSample {
        PathSample {
            s_m: self.s_m,
            x_m: self.x_m,
            y_m: self.y_m,
            heading_rad: self.heading_rad,
            curvature_per_m: self.curvature_per_m,
        }
    }

    /// The straight continuation of the path through this knot, at arc length `s_m`.
    fn extend(&self, s_m: f64) -> PathSample {
        let u = s_m - self.s_m;
        PathSample {
            s_m,
            x_m: self.x_m + u * self.heading_rad.cos(),
            y_m: self.y_m + u * self.heading_rad.sin(),
            heading_rad: self.heading_rad,
            curvature_per_m: 0.0,
        }
    }

    /// The exact curve a distance `u` past this knot (see [`Interpolation::Exact`]).
    fn exact(&self, u: f64) -> PathSample {
        let rate = self.curvature_rate_per_m2;
        let (dx, dy) = if rate == 0.0 {
            arc_offset(self.heading_rad, self.curvature_per_m, u)
        } else {
            clothoid_offset(self.heading_rad, self.curvature_per_m, rate, u)
        };
        PathSample {
            s_m: self.s_m + u,
            x_m: self.x_m + dx,
            y_m: self.y_m + dy,
            heading_rad: self.heading_rad + self.curvature_per_m * u + 0.5 * rate * u * u,
            curvature_per_m: self.curvature_per_m + rate * u,
        }
    }
}

/// sin(x)/x, accurate near 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// Displacement along a constant-curvature arc of length `u` from heading `heading_rad`: a
/// chord of length u·sinc(κu/2) at the mean heading (exact, and a line for κ = 0).
fn arc_offset(heading_rad: f64, curvature_per_m: f64, u: f64) -> (f64, f64) {
    let half_turn = 0.5 * curvature_per_m * u;
    let chord = u * sinc(half_turn);
    let mean = heading_rad + half_turn;
    (chord * mean.cos(), chord * mean.sin())
}

/// Displacement along a clothoid interval of length `u`: ∫₀ᵘ (cos θ, sin θ) dv with
/// θ(v) = θ₀ + κ₀v + ½κ′v², by 5-point Gauss–Legendre (exact to rounding over a knot interval).
fn clothoid_offset(heading_rad: f64, curvature_per_m: f64, rate_per_m2: f64, u: f64) -> (f64, f64) {
    const NODES: [f64; 5] = [
        -0.906_179_845_938_664,
        -0.538_469_310_105_683_1,
        0.0,
        0.538_469_310_105_683_1,
        0.906_179_845_938_664,
    ];
    const WEIGHTS: [f64; 5] = [
        0.236_926_885_056_189_1,
        0.478_628_670_499_366_5,
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
    ];
    let half = 0.5 * u;
    let (mut dx, mut dy) = (0.0, 0.0);
    for (node, weight) in NODES.iter().zip(WEIGHTS) {
        let v = half * (1.0 + node);
        let theta = heading_rad + curvature_per_m * v + 0.5 * rate_per_m2 * v * v;
        dx += weight * theta.cos();
        dy += weight * theta.sin();
    }
    (half * dx, half * dy)
}

/// `a` wrapped into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

/// A reference path; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// At least one knot; `s_m` increasing from 0.
    knots: Vec<Knot>,
    interpolation: Interpolation,
    /// The path is the whole straight line through its one knot ([`Path::straight`]).
    unbounded: bool,
}

impl Path {
    /// Straight line through (x, y) along heading (the default path of a scenario without
    /// `[path]`: lane keeping). Unbounded: s is measured from (x, y) and may be negative.
    pub fn straight(x_m: f64, y_m: f64, heading_rad: f64) -> Path {
        Path {
            knots: vec![Knot {
                s_m: 0.0,
                x_m,
                y_m,
                heading_rad,
                curvature_per_m: 0.0,
                curvature_rate_per_m2: 0.0,
            }],
            interpolation: Interpolation::Exact,
            unbounded: true,
        }
    }

    /// From the config; `points` are the CSV points if `points_file` is given (the caller
    /// parsed them; ignored otherwise). Field names in errors start with `path.`.
    pub fn from_config(
        config: &PathConfig,
        points: Option<&[(f64, f64)]>,
    ) -> Result<Path, FieldError> {
        let Some(file) = &config.points_file else {
            return Path::from_segments(
                config.start_x_m,
                config.start_y_m,
                config.start_heading_rad,
                &config.segments,
            )
            .map_err(|e| e.prefixed("path"));
        };
        if !config.segments.is_empty() {
            return Err(FieldError::new(
                "path.segments",
                format!("{} segments", config.segments.len()),
                "cannot be given together with points_file",
            ));
        }
        for (field, v) in [
            ("path.start_x_m", config.start_x_m),
            ("path.start_y_m", config.start_y_m),
            ("path.start_heading_rad", config.start_heading_rad),
        ] {
            if v != 0.0 {
                return Err(FieldError::new(
                    field,
                    v,
                    "applies to segments only; with points_file the points are the path",
                ));
            }
        }
        let Some(points) = points else {
            return Err(FieldError::new(
                "path.points_file",
                file.display(),
                "the points of the file were not supplied",
            ));
        };
        Path::from_points(points, config.smoothing_half_width_points)
            .map_err(|e| e.prefixed("path"))
    }

    /// Segments joined end to end from the start pose (x, y, heading). Field names in errors
    /// are relative to `[path]`, e.g. `segments[2].radius_m`.
    pub fn from_segments(
        x_m: f64,
        y_m: f64,
        heading_rad: f64,
        segments: &[SegmentConfig],
    ) -> Result<Path, FieldError> {
        for (field, v) in [
            ("start_x_m", x_m),
            ("start_y_m", y_m),
            ("start_heading_rad", heading_rad),
        ] {
            if !v.is_finite() {
                return Err(FieldError::new(field, v, "must be a finite number"));
            }
        }
        if segments.is_empty() {
            return Err(FieldError::new(
                "segments",
                "[]",
                "at least one segment is needed",
            ));
        }
        let mut knots = Vec::new();
        // Pose at the start of the current segment.
        let (mut s0, mut x0, mut y0, mut heading0) = (0.0, x_m, y_m, heading_rad);
        let mut curvature_end = 0.0;
        for (i, segment) in segments.iter().enumerate() {
            let field = format!("segments[{}]", i + 1);
            let (length_m, k0, k1) = segment.validated(&field)?;
            let rate = (k1 - k0) / length_m;
            let spacing = MAX_KNOT_SPACING_M.min(MAX_KNOT_TURN_RAD / k0.abs().max(k1.abs()));
            let intervals = (length_m / spacing).ceil();
            if !(intervals.is_finite() && knots.len() as f64 + intervals < MAX_KNOTS as f64) {
                return Err(FieldError::new(
                    format!("{field}.length_m"),
                    length_m,
                    format!(
                        "the path needs more than {MAX_KNOTS} knots (one per {MAX_KNOT_SPACING_M} m and \
                         per {MAX_KNOT_TURN_RAD} rad of turn)"
                    ),
                ));
            }
            // Lines and arcs: every knot from the segment start in closed form. Clothoids: each
            // knot from the one before by the same quadrature `at` uses, so the two agree.
            let n = intervals as usize;
            let h = length_m / intervals;
            let start = Knot {
                s_m: s0,
                x_m: x0,
                y_m: y0,
                heading_rad: heading0,
                curvature_per_m: k0,
                curvature_rate_per_m2: rate,
            };
            let mut knot = start;
            let mut here = 0.0;
            for j in 0..n {
                knots.push(knot);
                let next = if j + 1 == n {
                    length_m
                } else {
                    (j + 1) as f64 * h
                };
                let pose = if rate == 0.0 {
                    start.exact(next)
                } else {
                    knot.exact(next - here)
                };
                here = next;
                knot = Knot {
                    s_m: s0 + next,
                    x_m: pose.x_m,
                    y_m: pose.y_m,
                    heading_rad: heading0 + k0 * next + 0.5 * rate * next * next,
                    curvature_per_m: k0 + rate * next,
                    curvature_rate_per_m2: rate,
                };
            }
            (s0, x0, y0, heading0) = (knot.s_m, knot.x_m, knot.y_m, knot.heading_rad);
            curvature_end = k1;
        }
        knots.push(Knot {
            s_m: s0,
            x_m: x0,
            y_m: y0,
            heading_rad: heading0,
            curvature_per_m: curvature_end,
            curvature_rate_per_m2: 0.0,
        });
        Ok(Path {
            knots,
            interpolation: Interpolation::Exact,
            unbounded: false,
        })
    }

    /// A polyline through `points` after moving-average smoothing of half-width
    /// `smoothing_half_width_points` (see [`PathConfig::smoothing_half_width_points`]). Arc
    /// length is the chord sum; the heading at a point is the mean of its two chords'
    /// directions, its curvature their change over the mean chord length (at the ends, the
    /// neighbour's). Repeated consecutive points are dropped. Field names in errors are
    /// `points_file`.
    pub fn from_points(
        points: &[(f64, f64)],
        smoothing_half_width_points: usize,
    ) -> Result<Path, FieldError> {
        const FIELD: &str = "points_file";
        if let Some((i, p)) = points
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.0.is_finite() && p.1.is_finite()))
        {
            return Err(FieldError::new(
                FIELD,
                format!("({}, {})", p.0, p.1),
                format!("point {} is not finite", i + 1),
            ));
        }
        let distinct = dedup(points);
        let too_few = |n: usize| {
            FieldError::new(
                FIELD,
                format!("{n} distinct points"),
                "at least 3 distinct points are needed",
            )
        };
        if distinct.len() < 3 {
            return Err(too_few(distinct.len()));
        }
        let smoothed = dedup(&smooth(&distinct, smoothing_half_width_points));
        if smoothed.len() < 3 {
            return Err(too_few(smoothed.len()));
        }
        // Chord directions, unwrapped so the heading is continuous.
        let mut chord_len = Vec::with_capacity(smoothed.len() - 1);
        let mut chord_dir: Vec<f64> = Vec::with_capacity(smoothed.len() - 1);
        for w in smoothed.windows(2) {
            let (dx, dy) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
            let dir = dy.atan2(dx);
            let dir = match chord_dir.last() {
                Some(&prev) => prev + wrap_angle(dir - prev),
                None => dir,
            };
            chord_len.push(dx.hypot(dy));
            chord_dir.push(dir);
        }
        let last = smoothed.len() - 1;
        let mut knots: Vec<Knot> = Vec::with_capacity(smoothed.len());
        let mut s_m = 0.0;
        for (i, &(x_m, y_m)) in smoothed.iter().enumerate() {
            if i > 0 {
                s_m += chord_len[i - 1];
            }
            let (heading_rad, curvature_per_m) = if i == 0 {
                (chord_dir[0], 0.0)
            } else if i == last {
                (chord_dir[last - 1], 0.0)
            } else {
                let turn = chord_dir[i] - chord_dir[i - 1];
                (
                    0.5 * (chord_dir[i] + chord_dir[i - 1]),
                    turn / (0.5 * (chord_len[i] + chord_len[i - 1])),
                )
            };
            knots.push(Knot {
                s_m,
                x_m,
                y_m,
                heading_rad,
                curvature_per_m,
                curvature_rate_per_m2: 0.0,
            });
        }
        knots[0].curvature_per_m = knots[1].curvature_per_m;
        knots[last].curvature_per_m = knots[last - 1].curvature_per_m;
        for i in 0..last {
            knots[i].curvature_rate_per_m2 =
                (knots[i + 1].curvature_per_m - knots[i].curvature_per_m) / chord_len[i];
        }
        Ok(Path {
            knots,
            interpolation: Interpolation::Linear,
            unbounded: false,
        })
    }

    /// Total arc length, m (f64::INFINITY for [`Path::straight`]).
    pub fn length_m(&self) -> f64 {
        if self.unbounded {
            f64::INFINITY
        } else {
            self.last().s_m
        }
    }

    fn first(&self) -> &Knot {
        &self.knots[0]
    }

    fn last(&self) -> &Knot {
        &self.knots[self.knots.len() - 1]
    }

    /// The sample at arc length s; beyond either end the path continues as a straight line
    /// along its end heading (curvature 0 there), so a driver can go on past the end.
    pub fn at(&self, s_m: f64) -> PathSample {
        let (first, last) = (self.first(), self.last());
        if s_m.is_nan() {
            return PathSample {
                s_m,
                x_m: f64::NAN,
                y_m: f64::NAN,
                heading_rad: f64::NAN,
                curvature_per_m: f64::NAN,
            };
        }
        if s_m < first.s_m {
            return first.extend(s_m);
        }
        if s_m > last.s_m {
            return last.extend(s_m);
        }
        if s_m == last.s_m {
            return last.sample();
        }
        // first.s_m <= s_m < last.s_m, so 1 <= i <= len - 1.
        let i = self.knots.partition_point(|k| k.s_m <= s_m) - 1;
        let knot = &self.knots[i];
        match self.interpolation {
            Interpolation::Exact => knot.exact(s_m - knot.s_m),
            Interpolation::Linear => {
                let next = &self.knots[i + 1];
                let f = (s_m - knot.s_m) / (next.s_m - knot.s_m);
                let lerp = |a: f64, b: f64| a + f * (b - a);
                PathSample {
                    s_m,
                    x_m: lerp(knot.x_m, next.x_m),
                    y_m: lerp(knot.y_m, next.y_m),
                    heading_rad: lerp(knot.heading_rad, next.heading_rad),
                    curvature_per_m: lerp(knot.curvature_per_m, next.curvature_per_m),
                }
            }
        }
    }

    /// Closest point to (x, y); a point whose closest point is an end of the path projects onto
    /// that end's straight continuation (s < 0 or s > length). `s_hint_m`:
    /// the previous projection's s; when given, only arc lengths within ±[`HINT_WINDOW_M`] of
    /// it are searched, so a path that crosses itself (a figure-eight, a full circle's
    /// start/end) projects continuously and the cost is O(window), not O(path); a point whose
    /// closest point lies outside the window projects onto the window's edge. Without a hint,
    /// a global search.
    pub fn project(&self, x_m: f64, y_m: f64, s_hint_m: Option<f64>) -> Projection {
        let (lo, hi) = match s_hint_m {
            Some(h) if h.is_finite() => (h - HINT_WINDOW_M, h + HINT_WINDOW_M),
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let (first, last) = (self.first(), self.last());
        // Arc length along the straight continuation through `knot`, within the window.
        let continuation = |knot: &Knot, lo: f64, hi: f64| {
            let along = (x_m - knot.x_m) * knot.heading_rad.cos()
                + (y_m - knot.y_m) * knot.heading_rad.sin();
            (knot.s_m + along).clamp(lo, hi)
        };
        // The nearest point of the curve itself; a point whose nearest curve point is an end
        // goes on to that end's continuation (only then, or the continuation of a closed path
        // would cut across its other end).
        let s_m = match self.closest_chord(x_m, y_m, lo, hi) {
            Some((i, s_chord)) => {
                let s_m = match self.interpolation {
                    Interpolation::Linear => s_chord,
                    Interpolation::Exact => {
                        let a = self.knots[i.saturating_sub(1)].s_m.max(lo);
                        let b = self.knots[(i + 2).min(self.knots.len() - 1)].s_m.min(hi);
                        self.refine(x_m, y_m, a, b, s_chord)
                    }
                };
                if s_m >= last.s_m && hi > last.s_m {
                    continuation(last, last.s_m, hi)
                } else if s_m <= first.s_m && lo < first.s_m {
                    continuation(first, lo, first.s_m)
                } else {
                    s_m
                }
            }
            // No chord in the window: a straight line, or a window wholly past one end.
            None if lo >= last.s_m => continuation(last, lo, hi),
            None => continuation(first, lo, hi),
        };
        let point = self.at(s_m);
        let (dx, dy) = (x_m - point.x_m, y_m - point.y_m);
        let cross = point.heading_rad.cos() * dy - point.heading_rad.sin() * dx;
        let distance = dx.hypot(dy);
        Projection {
            point,
            lateral_error_m: if cross < 0.0 { -distance } else { distance },
        }
    }

    /// The chord (knot i to i + 1, clipped to [lo, hi]) nearest (x, y), and the arc length of
    /// its nearest point, interpolated linearly along it.
    fn closest_chord(&self, x_m: f64, y_m: f64, lo: f64, hi: f64) -> Option<(usize, f64)> {
        let n = self.knots.len();
        let i0 = self
            .knots
            .partition_point(|k| k.s_m <= lo)
            .saturating_sub(1);
        let i1 = self.knots.partition_point(|k| k.s_m < hi).min(n - 1);
        let mut best: Option<(f64, usize, f64)> = None;
        for i in i0..i1 {
            let (k, next) = (&self.knots[i], &self.knots[i + 1]);
            let (a, b) = (k.s_m.max(lo), next.s_m.min(hi));
            if a > b {
                continue;
            }
            let h = next.s_m - k.s_m;
            let (ex, ey) = ((next.x_m - k.x_m) / h, (next.y_m - k.y_m) / h);
            // Chord point at arc length s: knot + (s − s_k)·(ex, ey).
            let (px, py) = (x_m - k.x_m, y_m - k.y_m);
            let e2 = ex * ex + ey * ey;
            let u = if e2 > 0.0 {
                (px * ex + py * ey) / e2
            } else {
                0.0
            };
            let u = u.clamp(a - k.s_m, b - k.s_m);
            let d2 = (px - u * ex).powi(2) + (py - u * ey).powi(2);
            if best.is_none_or(|(b, _, _)| d2 < b) {
                // Exactly on the knots at the chord's ends, so a path's ends are recognised.
                let s_m = if u == h { next.s_m } else { k.s_m + u };
                best = Some((d2, i, s_m));
            }
        }
        best.map(|(_, i, s)| (i, s))
    }

    /// The arc length in [a, b] nearest (x, y) on the exact curve: the root of
    /// g(s) = (p(s) − q)·t(s), whose slope is 1 − κe, by Newton's method safeguarded by
    /// bisection, starting from `s_start`.
    fn refine(&self, x_m: f64, y_m: f64, a: f64, b: f64, s_start: f64) -> f64 {
        let g = |s: f64| {
            let p = self.at(s);
            let (c, sn) = (p.heading_rad.cos(), p.heading_rad.sin());
            let (dx, dy) = (p.x_m - x_m, p.y_m - y_m);
            // g and g' = 1 + κ (p − q)·n.
            (
                dx * c + dy * sn,
                1.0 + p.curvature_per_m * (-dx * sn + dy * c),
            )
        };
        let (mut a, mut b) = (a, b);
        if g(a).0 >= 0.0 {
            return a;
        }
        if g(b).0 <= 0.0 {
            return b;
        }
        let mut s = s_start.clamp(a, b);
        for _ in 0..100 {
            let (gs, slope) = g(s);
            if gs == 0.0 {
                break;
            }
            if gs < 0.0 {
                a = s;
            } else {
                b = s;
            }
            let newton = s - gs / slope;
            let next = if slope > 0.0 && (a..=b).contains(&newton) {
                newton
            } else {
                0.5 * (a + b)
            };
            let step = (next - s).abs();
            s = next;
            if step <= 1e-14 * (1.0 + s.abs()) {
                break;
            }
        }
        s
    }
}

/// `points` without consecutive repeats.
fn dedup(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for &p in points {
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    out
}

/// Moving average of half-width `half_width`, shrinking symmetrically at the ends (which stay
/// put).
fn smooth(points: &[(f64, f64)], half_width: usize) -> Vec<(f64, f64)> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let w = half_width.min(i).min(n - 1 - i);
            let window = &points[i - w..=i + w];
            let count = window.len() as f64;
            let (sx, sy) = window
                .iter()
                .fold((0.0, 0.0), |(sx, sy), p| (sx + p.0, sy + p.1));
            (sx / count, sy / count)
        })
        .collect()
}

/// Parses a `x_m,y_m` CSV (see [`crate::table::parse_pairs`]).
pub fn parse_points_csv(text: &str) -> Result<Vec<(f64, f64)>, String> {
    Ok(crate::table::parse_pairs(text, ["x_m", "y_m"])?
        .into_iter()
        .map(|(_, x, y)| (x, y))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn segments(start: (f64, f64, f64), segments: &[SegmentConfig]) -> Path {
        match Path::from_segments(start.0, start.1, start.2, segments) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        }
    }

    fn circle(radius_m: f64) -> Path {
        segments(
            (0.0, 0.0, 0.0),
            &[SegmentConfig::Arc {
                length_m: 2.0 * PI * radius_m.abs(),
                radius_m,
            }],
        )
    }

    /// Fresnel integrals C(t) = ∫₀ᵗ cos(πu²/2) du and S(t) by their power series.
    fn fresnel(t: f64) -> (f64, f64) {
        let z = 0.5 * PI * t * t;
        let (mut c, mut s) = (0.0, 0.0);
        // Term n of C: (−1)ⁿ zⁿ·² t / ((2n)! (4n+1)); of S: (−1)ⁿ z²ⁿ⁺¹ t / ((2n+1)! (4n+3)).
        let mut power = t; // t · z^k / k!
        for k in 0..60 {
            let sign = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
            if k % 2 == 0 {
                c += sign * power / (2.0 * k as f64 + 1.0);
            } else {
                s += sign * power / (2.0 * k as f64 + 1.0);
            }
            power *= z / (k as f64 + 1.0);
        }
        (c, s)
    }

    #[test]
    fn full_circle_closes_with_heading_two_pi() {
        let r = 40.0;
        let p = circle(r);
        assert!(close(p.length_m(), 2.0 * PI * r, 1e-12));
        let end = p.at(p.length_m());
        assert!(
            close(end.x_m, 0.0, 1e-6) && close(end.y_m, 0.0, 1e-6),
            "{end:?}"
        );
        assert!(close(end.heading_rad, 2.0 * PI, 1e-12));
        // Every point, on and between knots, lies on the circle about (0, R).
        for i in 0..=1000 {
            let q = p.at(i as f64 * 0.2513);
            let radius = q.x_m.hypot(q.y_m - r);
            assert!(close(radius, r, 1e-6 * r), "s {} radius {radius}", q.s_m);
            assert!(close(q.heading_rad, q.s_m / r, 1e-12));
            assert!(close(q.curvature_per_m, 1.0 / r, 1e-15));
        }
        // A right-hand circle turns the other way, about (0, −R).
        let right = circle(-r);
        let q = right.at(0.5 * PI * r);
        assert!(close(q.x_m, r, 1e-9) && close(q.y_m, -r, 1e-9), "{q:?}");
        assert!(close(q.heading_rad, -0.5 * PI, 1e-12));
    }

    #[test]
    fn clothoid_matches_fresnel_integrals() {
        // κ from 0 to κ₁ over L: θ = s²/(2A²) with A² = L/κ₁, and
        // (x, y) = A√π (C(s/(A√π)), S(s/(A√π))).
        for (length_m, k1) in [(50.0, 1.0 / 40.0), (100.0, 1.0 / 40.0), (100.0, -0.05)] {
            let p = segments(
                (0.0, 0.0, 0.0),
                &[SegmentConfig::Clothoid {
                    length_m,
                    curvature_start_per_m: 0.0,
                    curvature_end_per_m: k1,
                }],
            );
            let scale = (length_m / k1.abs()).sqrt() * PI.sqrt();
            for s in [0.0, 0.37, 12.5, 33.3, length_m * 0.999, length_m] {
                let q = p.at(s);
                let (c, sf) = fresnel(s / scale);
                let (x, y) = (scale * c, k1.signum() * scale * sf);
                assert!(
                    close(q.x_m, x, 1e-9) && close(q.y_m, y, 1e-9),
                    "s {s}: {q:?} vs ({x}, {y})"
                );
                assert!(close(q.heading_rad, 0.5 * k1 * s * s / length_m, 1e-12));
                assert!(close(q.curvature_per_m, k1 * s / length_m, 1e-15));
            }
        }
    }

    #[test]
    fn composite_is_continuous_and_ends_where_geometry_says() {
        let (r, line) = (20.0, 10.0);
        let heading = 0.3;
        let p = segments(
            (5.0, -2.0, heading),
            &[
                SegmentConfig::Line { length_m: line },
                SegmentConfig::Arc {
                    length_m: 0.5 * PI * r,
                    radius_m: r,
                },
                SegmentConfig::Line { length_m: line },
            ],
        );
        let total = 2.0 * line + 0.5 * PI * r;
        assert!(close(p.length_m(), total, 1e-12));
        // In the start frame the end is at (line + r, r + line), heading +90°.
        let (c, s) = (heading.cos(), heading.sin());
        let (fx, fy) = (line + r, r + line);
        let end = p.at(total);
        assert!(
            close(end.x_m, 5.0 + c * fx - s * fy, 1e-9)
                && close(end.y_m, -2.0 + s * fx + c * fy, 1e-9)
        );
        assert!(close(end.heading_rad, heading + 0.5 * PI, 1e-12));
        for joint in [line, line + 0.5 * PI * r] {
            let (before, after) = (p.at(joint - 1e-7), p.at(joint + 1e-7));
            let gap = (after.x_m - before.x_m).hypot(after.y_m - before.y_m);
            assert!(close(gap, 2e-7, 1e-9), "joint {joint}: gap {gap}");
            assert!(close(before.heading_rad, after.heading_rad, 1e-8));
        }
        // Curvature switches at the joints: the arc's from s = line on.
        assert_eq!(p.at(line - 1e-9).curvature_per_m, 0.0);
        assert!(close(p.at(line).curvature_per_m, 1.0 / r, 1e-15));
        assert_eq!(p.at(line + 0.5 * PI * r).curvature_per_m, 0.0);
    }

    #[test]
    fn projection_signs_and_values() {
        let line = segments((0.0, 0.0, 0.0), &[SegmentConfig::Line { length_m: 100.0 }]);
        let on_left = line.project(30.0, 2.0, None);
        assert!(
            close(on_left.point.s_m, 30.0, 1e-12) && close(on_left.lateral_error_m, 2.0, 1e-12)
        );
        let on_right = line.project(30.0, -1.5, None);
        assert!(close(on_right.lateral_error_m, -1.5, 1e-12));
        // Beyond the ends: the straight continuations.
        let past = line.project(130.0, -1.0, None);
        assert!(close(past.point.s_m, 130.0, 1e-12) && close(past.lateral_error_m, -1.0, 1e-12));
        let before = line.project(-20.0, 3.0, None);
        assert!(close(before.point.s_m, -20.0, 1e-12) && close(before.lateral_error_m, 3.0, 1e-12));

        // Left circle of radius 40 about (0, 40): outside is to the right of the path.
        let r = 40.0;
        let p = circle(r);
        for angle in [0.3, 1.0, 2.5, 4.0, 5.9] {
            for (radius, lateral) in [(41.0, -1.0), (39.0, 1.0), (30.0, 10.0)] {
                let (x, y) = (radius * f64::sin(angle), r - radius * f64::cos(angle));
                let q = p.project(x, y, None);
                assert!(
                    close(q.lateral_error_m, lateral, 1e-6),
                    "angle {angle} r {radius}: {q:?}"
                );
                assert!(close(q.point.s_m, angle * r, 1e-6));
            }
        }

        // The unbounded straight line, backwards and forwards.
        let s = Path::straight(1.0, 1.0, 0.5 * PI);
        assert_eq!(s.length_m(), f64::INFINITY);
        let q = s.project(0.0, -10.0, None);
        assert!(close(q.point.s_m, -11.0, 1e-12) && close(q.lateral_error_m, 1.0, 1e-12));
        let q = s.project(2.0, 500.0, Some(496.0));
        assert!(close(q.point.s_m, 499.0, 1e-12) && close(q.lateral_error_m, -1.0, 1e-12));
    }

    #[test]
    fn hinted_projection_is_continuous_across_a_circle_start() {
        let r = 40.0;
        let p = circle(r);
        let length = p.length_m();
        // A point 0.5 m of arc past the start, seen from the start...
        let (x, y) = (r * f64::sin(0.5 / r), r - r * f64::cos(0.5 / r));
        assert!(close(p.project(x, y, None).point.s_m, 0.5, 1e-6));
        // ...and from the end: it continues past the end on the tangent instead of jumping back.
        let q = p.project(x, y, Some(length - 0.5));
        assert!(
            close(q.point.s_m, length + r * f64::sin(0.5 / r), 1e-9),
            "{q:?}"
        );
        // Without a hint, a point just before the start is nearest the circle's end.
        let q = p.project(41.0 * f64::sin(-0.1), r - 41.0 * f64::cos(-0.1), None);
        assert!(close(q.point.s_m, length - 0.1 * r, 1e-6) && close(q.lateral_error_m, -1.0, 1e-6));
        // Walking round with hints: s grows steadily, never jumps.
        let mut hint = Some(0.0);
        let mut prev = -1.0;
        for i in 0..=200 {
            let angle = i as f64 * 2.0 * PI / 200.0;
            let (x, y) = (41.0 * angle.sin(), r - 41.0 * angle.cos());
            let q = p.project(x, y, hint);
            assert!(q.point.s_m > prev, "step {i}: {} after {prev}", q.point.s_m);
            assert!(close(q.point.s_m, angle * r, 1e-6), "step {i}: {q:?}");
            prev = q.point.s_m;
            hint = Some(q.point.s_m);
        }
        assert!(prev > length - 1e-6);
        // Far from the hint, the window's edge.
        let q = p.project(0.0, 2.0 * r, Some(0.0));
        assert!(close(q.point.s_m, HINT_WINDOW_M, 1e-9), "{q:?}");
    }

    #[test]
    fn points_of_a_circle_give_its_curvature() {
        let r = 40.0;
        // A half circle every 1 m of arc, start and end kept.
        let n = (PI * r) as usize;
        let pts: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let a = i as f64 / r;
                (r * a.sin(), r - r * a.cos())
            })
            .collect();
        let p = match Path::from_points(&pts, 2) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        };
        let start = p.at(0.0);
        assert_eq!((start.x_m, start.y_m), pts[0]);
        let end = p.at(p.length_m());
        assert_eq!((end.x_m, end.y_m), pts[n]);
        assert!(close(p.length_m(), n as f64, 0.01 * n as f64));
        for i in 5..(n - 5) {
            let q = p.at(i as f64 + 0.3);
            assert!(
                close(q.curvature_per_m, 1.0 / r, 0.02 / r),
                "s {}: {}",
                q.s_m,
                q.curvature_per_m
            );
            assert!(close(wrap_angle(q.heading_rad - q.s_m / r), 0.0, 0.01));
        }
        // Outside by 1 m, less the 2.5 cm the smoothing pulled the radius in by.
        let q = p.project(41.0 * f64::sin(1.5), r - 41.0 * f64::cos(1.5), None);
        assert!(close(q.lateral_error_m, -1.025, 0.005), "{q:?}");
        assert!(close(q.point.s_m, 1.5 * r, 0.1), "{q:?}");
    }

    #[test]
    fn invalid_inputs_name_their_field() {
        let err = |r: Result<Path, FieldError>| match r {
            Ok(_) => panic!("accepted"),
            Err(e) => e.field,
        };
        let arc = |length_m, radius_m| SegmentConfig::Arc { length_m, radius_m };
        let line = SegmentConfig::Line { length_m: 1.0 };
        assert_eq!(err(Path::from_segments(0.0, 0.0, 0.0, &[])), "segments");
        assert_eq!(
            err(Path::from_segments(
                f64::NAN,
                0.0,
                0.0,
                std::slice::from_ref(&line)
            )),
            "start_x_m"
        );
        assert_eq!(
            err(Path::from_segments(
                0.0,
                0.0,
                0.0,
                &[line.clone(), arc(1.0, 0.0)]
            )),
            "segments[2].radius_m"
        );
        assert_eq!(
            err(Path::from_segments(0.0, 0.0, 0.0, &[arc(-1.0, 5.0)])),
            "segments[1].length_m"
        );
        assert_eq!(
            err(Path::from_segments(0.0, 0.0, 0.0, &[arc(1e12, 5.0)])),
            "segments[1].length_m"
        );
        let clothoid = SegmentConfig::Clothoid {
            length_m: 1.0,
            curvature_start_per_m: 0.0,
            curvature_end_per_m: f64::INFINITY,
        };
        assert_eq!(
            err(Path::from_segments(0.0, 0.0, 0.0, &[clothoid])),
            "segments[1].curvature_end_per_m"
        );
        // Duplicates are dropped before counting.
        assert_eq!(
            err(Path::from_points(&[(0.0, 0.0), (0.0, 0.0), (1.0, 0.0)], 2)),
            "points_file"
        );
        assert_eq!(
            err(Path::from_points(
                &[(0.0, 0.0), (1.0, f64::NAN), (2.0, 0.0)],
                2
            )),
            "points_file"
        );
        assert!(Path::from_points(&[(0.0, 0.0), (0.0, 0.0), (1.0, 0.0), (2.0, 0.5)], 2).is_ok());

        let config: PathConfig = match toml::from_str(
            "start_heading_rad = 0.1\n[[segments]]\ntype = \"arc\"\nlength_m = 10\nradius_m = 0\n",
        ) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(
            err(Path::from_config(&config, None)),
            "path.segments[1].radius_m"
        );
        let points = PathConfig {
            points_file: Some("track.csv".into()),
            ..config
        };
        assert_eq!(err(Path::from_config(&points, None)), "path.segments");
        let points = PathConfig {
            segments: Vec::new(),
            ..points
        };
        assert_eq!(
            err(Path::from_config(&points, None)),
            "path.start_heading_rad"
        );
        let points = PathConfig {
            start_heading_rad: 0.0,
            smoothing_half_width_points: 0,
            ..points
        };
        assert_eq!(err(Path::from_config(&points, None)), "path.points_file");
        let pts = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.1)];
        assert!(close(
            match Path::from_config(&points, Some(&pts)) {
                Ok(p) => p.length_m(),
                Err(e) => panic!("{e}"),
            },
            1.0 + 1.0f64.hypot(0.1),
            1e-12
        ));
    }

    #[test]
    fn config_reads_from_toml() {
        let text = r#"
            start_x_m = 1.5
            [[segments]]
            type = "line"
            length_m = 20
            [[segments]]
            type = "clothoid"
            length_m = 30
            curvature_start_per_m = 0
            curvature_end_per_m = -0.025
        "#;
        let config: PathConfig = match toml::from_str(text) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(config.smoothing_half_width_points, 2);
        assert_eq!(
            config.segments[1],
            SegmentConfig::Clothoid {
                length_m: 30.0,
                curvature_start_per_m: 0.0,
                curvature_end_per_m: -0.025
            }
        );
        assert!(
            toml::from_str::<PathConfig>(
                "[[segments]]\ntype = \"line\"\nlength_m = 1\nradius_m = 2\n"
            )
            .is_err()
        );
        assert!(toml::from_str::<PathConfig>("start_z_m = 1\n").is_err());
    }

    #[test]
    fn csv_points_parse_and_errors_locate_the_row() {
        let ok = parse_points_csv("x_m,y_m\n0,0\n\n1.5, -2\r\n3,4e-1\n");
        assert_eq!(ok, Ok(vec![(0.0, 0.0), (1.5, -2.0), (3.0, 0.4)]));
        assert_eq!(
            parse_points_csv("\nx_m,y_m\n0,abc\n"),
            Err("line 3: y_m is not a finite number: `0,abc`".to_string())
        );
    }
}
