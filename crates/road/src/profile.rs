//! Road profiles (`[road]` in a scenario): heights p(x, y) added along the vertical to the road
//! plane, from discrete obstacles, a generated ISO 8608 random road and a heightfield grid (a
//! CSV file or an ASAM OpenCRG file). World x–y coordinates, m; heights in m, up positive.
//! Engine-free: the physics scene samples [`RoadProfile::height_m`] under each wheel.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::spectrum::fft_in_place;
use evsim_vehicle::FieldError;

/// `[road]`: what lies on the road plane (all absent: the plane alone).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadConfig {
    /// Discrete obstacles, `[[road.obstacles]]`.
    #[serde(default)]
    pub obstacles: Vec<ObstacleConfig>,
    /// A generated ISO 8608 random road, `[road.iso8608]`.
    #[serde(default)]
    pub iso8608: Option<Iso8608Config>,
    /// A heightfield, `[road.heightfield]`.
    #[serde(default)]
    pub heightfield: Option<HeightfieldConfig>,
}

/// The shape of an obstacle along x (ξ = (x − x_m) / length_m in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// h sin(π ξ).
    HalfSineBump,
    /// A rectangular cleat: h over the whole length (vertical edges).
    Cleat,
    /// A rectangular pothole: −h over the whole length.
    Pothole,
    /// A round-top speed hump: h (1 − (2ξ − 1)²), a parabola.
    SpeedHump,
}

/// `[[road.obstacles]]`: one obstacle across the road (or across part of it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleConfig {
    /// `half_sine_bump`, `cleat`, `pothole` or `speed_hump`.
    pub kind: ObstacleKind,
    /// Where it starts along world x, m.
    pub x_m: f64,
    /// Its length along x, m (> 0).
    pub length_m: f64,
    /// Its height, m (> 0; a pothole's depth).
    pub height_m: f64,
    /// Its lateral extent, world y from and to, m (default: across the whole road).
    #[serde(default)]
    pub y_range_m: Option<[f64; 2]>,
}

impl ObstacleConfig {
    /// Height at (x, y), m.
    pub fn height_m(&self, x: f64, y: f64) -> f64 {
        let xi = (x - self.x_m) / self.length_m;
        if !(0.0..=1.0).contains(&xi) {
            return 0.0;
        }
        if let Some([lo, hi]) = self.y_range_m
            && !(lo..=hi).contains(&y)
        {
            return 0.0;
        }
        let h = self.height_m;
        match self.kind {
            ObstacleKind::HalfSineBump => h * (std::f64::consts::PI * xi).sin(),
            ObstacleKind::Cleat => h,
            ObstacleKind::Pothole => -h,
            ObstacleKind::SpeedHump => h * (1.0 - (2.0 * xi - 1.0).powi(2)),
        }
    }

    fn validate(&self, at: &str) -> Result<(), FieldError> {
        if !self.x_m.is_finite() {
            return Err(FieldError::new(
                format!("{at}.x_m"),
                self.x_m,
                "must be finite",
            ));
        }
        for (field, v) in [("length_m", self.length_m), ("height_m", self.height_m)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FieldError::new(format!("{at}.{field}"), v, "must be > 0"));
            }
        }
        if let Some([lo, hi]) = self.y_range_m
            && !(lo.is_finite() && hi.is_finite() && lo < hi)
        {
            return Err(FieldError::new(
                format!("{at}.y_range_m"),
                format!("[{lo}, {hi}]"),
                "must be [from, to] with from < to",
            ));
        }
        Ok(())
    }
}

/// How the two wheel tracks of an ISO 8608 road relate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tracks {
    /// One profile under both tracks (no roll input).
    #[default]
    Correlated,
    /// Two profiles of the same class from independent phases.
    Independent,
}

/// `[road.iso8608]`: a random road of an ISO 8608 class along world x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iso8608Config {
    /// Road class `A` to `H`: the displacement PSD G_d(n) = G_d(n₀) (n / n₀)^−2 with
    /// n₀ = 0.1 cycle/m and G_d(n₀) the class's geometric mean, 16·4^k 10⁻⁶ m³ (A: k = 0).
    pub class: String,
    /// Seed of the random phases (default 1).
    #[serde(default = "one")]
    pub seed: u64,
    /// Where the profile starts along x, m (default 0).
    #[serde(default)]
    pub start_x_m: f64,
    /// Its length, m (> 0). Over the first and last 5 m (or a tenth of the length, if less)
    /// it fades in and out with a cosine taper, so that the wheels enter and leave it smoothly.
    pub length_m: f64,
    /// Shortest wavelength, m (default 0.1: below the tyre's footprint).
    #[serde(default = "shortest")]
    pub wavelength_min_m: f64,
    /// Longest wavelength, m (default 100).
    #[serde(default = "longest")]
    pub wavelength_max_m: f64,
    /// `correlated` (default) or `independent`.
    #[serde(default)]
    pub tracks: Tracks,
    /// Lateral distance between the two tracks, m (default 1.5); they lie at y = ±half of it,
    /// and the height is interpolated linearly between them and held beyond.
    #[serde(default = "track_spacing")]
    pub track_spacing_m: f64,
}

fn one() -> u64 {
    1
}
fn shortest() -> f64 {
    0.1
}
fn longest() -> f64 {
    100.0
}
fn track_spacing() -> f64 {
    1.5
}

/// ISO 8608's reference spatial frequency n₀, cycle/m.
pub const ISO8608_N0: f64 = 0.1;

impl Iso8608Config {
    /// G_d(n₀) of the class, m³ (geometric mean of its band).
    pub fn gd_n0_m3(&self) -> Option<f64> {
        let k = "ABCDEFGH"
            .find(self.class.as_str())
            .filter(|_| self.class.len() == 1)?;
        Some(16e-6 * 4f64.powi(k as i32))
    }

    /// The displacement PSD G_d(n), m³ (m² per cycle/m), inside the wavelength band; 0 outside.
    pub fn psd_m3(&self, n: f64) -> f64 {
        let band = 1.0 / self.wavelength_max_m..=1.0 / self.wavelength_min_m;
        match self.gd_n0_m3() {
            Some(g) if band.contains(&n) => g * (n / ISO8608_N0).powi(-2),
            _ => 0.0,
        }
    }

    fn validate(&self) -> Result<(), FieldError> {
        if self.gd_n0_m3().is_none() {
            return Err(FieldError::new(
                "road.iso8608.class",
                format!("\"{}\"", self.class),
                "must be one of A, B, C, D, E, F, G, H",
            ));
        }
        if !self.start_x_m.is_finite() {
            return Err(FieldError::new(
                "road.iso8608.start_x_m",
                self.start_x_m,
                "must be finite",
            ));
        }
        for (field, v) in [
            ("length_m", self.length_m),
            ("wavelength_min_m", self.wavelength_min_m),
            ("track_spacing_m", self.track_spacing_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FieldError::new(
                    format!("road.iso8608.{field}"),
                    v,
                    "must be > 0",
                ));
            }
        }
        if !(self.wavelength_max_m.is_finite() && self.wavelength_max_m > self.wavelength_min_m) {
            return Err(FieldError::new(
                "road.iso8608.wavelength_max_m",
                self.wavelength_max_m,
                format!("must exceed wavelength_min_m = {}", self.wavelength_min_m),
            ));
        }
        if self.length_m / (self.wavelength_min_m / 4.0) > MAX_PROFILE_SAMPLES as f64 {
            return Err(FieldError::new(
                "road.iso8608.length_m",
                self.length_m,
                format!(
                    "needs more than {MAX_PROFILE_SAMPLES} samples at a quarter of wavelength_min_m = {} m",
                    self.wavelength_min_m
                ),
            ));
        }
        Ok(())
    }

    /// The profile of each track on a grid of a quarter of the shortest wavelength: a sum of
    /// cosines at the DFT frequencies k/(N Δx) inside the band, amplitudes √(2 G_d(n_k) Δn)
    /// and phases from `seed` (a second set for the right track when independent), by one
    /// inverse FFT; then the tapers.
    fn generate(&self) -> SampledTracks {
        let dx = self.wavelength_min_m / 4.0;
        let samples = (self.length_m / dx).ceil() as usize + 1;
        let n = samples.next_power_of_two();
        let dn = 1.0 / (n as f64 * dx);
        let mut rng = SplitMix64(self.seed);
        let mut track = || {
            let (mut re, mut im) = (vec![0.0; n], vec![0.0; n]);
            for k in 1..n / 2 {
                let amplitude = (2.0 * self.psd_m3(k as f64 * dn) * dn).sqrt();
                let phase = 2.0 * std::f64::consts::PI * rng.unit();
                if amplitude > 0.0 {
                    re[k] = amplitude * phase.cos();
                    im[k] = amplitude * phase.sin();
                }
            }
            fft_in_place(&mut re, &mut im, true);
            re.truncate(samples);
            let taper_m = (0.1 * self.length_m).min(5.0);
            for (j, h) in re.iter_mut().enumerate() {
                let x = j as f64 * dx;
                let edge = x.min(self.length_m - x).max(0.0);
                if edge < taper_m {
                    *h *= 0.5 - 0.5 * (std::f64::consts::PI * edge / taper_m).cos();
                }
            }
            re
        };
        let left = track();
        let right = match self.tracks {
            Tracks::Correlated => None,
            Tracks::Independent => Some(track()),
        };
        SampledTracks {
            start_x_m: self.start_x_m,
            dx_m: dx,
            left,
            right,
            half_spacing_m: self.track_spacing_m / 2.0,
        }
    }
}

/// Most samples a generated profile or a heightfield may have.
pub const MAX_PROFILE_SAMPLES: usize = 1 << 22;

/// A 64-bit SplitMix generator (Steele, Lea and Flood 2014): reproducible phases from a seed.
struct SplitMix64(u64);

impl SplitMix64 {
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Two tracks sampled along x.
#[derive(Debug, Clone, PartialEq)]
struct SampledTracks {
    start_x_m: f64,
    dx_m: f64,
    left: Vec<f64>,
    /// None: the left profile under both.
    right: Option<Vec<f64>>,
    half_spacing_m: f64,
}

/// Linear interpolation of samples every `dx` from `x0`; 0 outside.
fn sampled_at(samples: &[f64], x0: f64, dx: f64, x: f64) -> f64 {
    let u = (x - x0) / dx;
    if !(u.is_finite() && u >= 0.0) || u >= (samples.len() - 1) as f64 {
        return 0.0;
    }
    let j = u as usize;
    let f = u - j as f64;
    samples[j] * (1.0 - f) + samples[j + 1] * f
}

impl SampledTracks {
    fn height_m(&self, x: f64, y: f64) -> f64 {
        let left = sampled_at(&self.left, self.start_x_m, self.dx_m, x);
        let Some(right) = &self.right else {
            return left;
        };
        let right = sampled_at(right, self.start_x_m, self.dx_m, x);
        let w = ((y + self.half_spacing_m) / (2.0 * self.half_spacing_m)).clamp(0.0, 1.0);
        right * (1.0 - w) + left * w
    }
}

/// `[road.heightfield]`: a regular grid of heights from a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightfieldConfig {
    /// The file, relative to the scenario: a CSV with header `x_m,y_m,z_m` and one row per
    /// grid node (any order; every node of a regular grid exactly once), or an OpenCRG `.crg`
    /// file (its ASCII form).
    pub file: PathBuf,
    /// Where the grid's origin (x = 0, y = 0 of the file) lies in the world, m (default [0, 0]).
    #[serde(default)]
    pub origin_m: [f64; 2],
}

/// A regular grid of heights, bilinearly interpolated; outside it the nearest edge's height
/// is held.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightGrid {
    /// x of the first column, m.
    x0_m: f64,
    /// y of the first row, m.
    y0_m: f64,
    /// Spacing along x, m.
    dx_m: f64,
    /// Spacing along y, m.
    dy_m: f64,
    /// Nodes along x (≥ 2).
    nx: usize,
    /// Nodes along y (≥ 2).
    ny: usize,
    /// Heights, row-major in y: `z[iy * nx + ix]`, m.
    z_m: Vec<f64>,
}

impl HeightGrid {
    /// A grid of `nx` × `ny` nodes (at least 2 × 2) from (`x0_m`, `y0_m`), `dx_m` and `dy_m`
    /// apart (> 0), heights `z_m[iy * nx + ix]` (finite).
    pub fn new(
        (x0_m, y0_m): (f64, f64),
        (dx_m, dy_m): (f64, f64),
        (nx, ny): (usize, usize),
        z_m: Vec<f64>,
    ) -> Result<Self, String> {
        if nx < 2 || ny < 2 || z_m.len() != nx * ny {
            return Err(format!(
                "{nx} × {ny} nodes with {} heights: need at least 2 × 2, one height each",
                z_m.len()
            ));
        }
        if !(dx_m > 0.0 && dy_m > 0.0 && dx_m.is_finite() && dy_m.is_finite()) {
            return Err(format!("spacing {dx_m} × {dy_m} m: must be > 0"));
        }
        if !(x0_m.is_finite() && y0_m.is_finite()) || z_m.iter().any(|z| !z.is_finite()) {
            return Err("the grid's origin and heights must be finite".into());
        }
        Ok(Self {
            x0_m,
            y0_m,
            dx_m,
            dy_m,
            nx,
            ny,
            z_m,
        })
    }

    /// Nodes along x and y.
    pub fn size(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// The grid moved by (`dx_m`, `dy_m`).
    pub fn shifted(mut self, dx_m: f64, dy_m: f64) -> Self {
        self.x0_m += dx_m;
        self.y0_m += dy_m;
        self
    }

    /// Bilinear height at (x, y), m (edges held outside).
    pub fn height_m(&self, x: f64, y: f64) -> f64 {
        let u = ((x - self.x0_m) / self.dx_m).clamp(0.0, (self.nx - 1) as f64);
        let v = ((y - self.y0_m) / self.dy_m).clamp(0.0, (self.ny - 1) as f64);
        let (i, j) = ((u as usize).min(self.nx - 2), (v as usize).min(self.ny - 2));
        let (fu, fv) = (u - i as f64, v - j as f64);
        let (row, z) = (j * self.nx + i, &self.z_m);
        let low = z[row] + (z[row + 1] - z[row]) * fu;
        let high = z[row + self.nx] + (z[row + self.nx + 1] - z[row + self.nx]) * fu;
        low + (high - low) * fv
    }

    /// Reads a `x_m,y_m,z_m` CSV grid (see [`HeightfieldConfig::file`]). Errors name the line.
    pub fn from_csv(text: &str) -> Result<Self, String> {
        let rows: Vec<(usize, f64, f64, f64)> =
            crate::table::parse_rows(text, ["x_m", "y_m", "z_m"])?
                .into_iter()
                .map(|(n, [x, y, z])| (n, x, y, z))
                .collect();
        let axis = |values: Vec<f64>, name: &str| -> Result<(f64, f64, usize), String> {
            let mut v = values;
            v.sort_by(f64::total_cmp);
            v.dedup();
            let (first, n) = (v[0], v.len());
            if n < 2 {
                return Err(format!(
                    "the grid needs at least two distinct {name} values"
                ));
            }
            let d = (v[n - 1] - first) / (n - 1) as f64;
            if let Some(w) = v
                .windows(2)
                .find(|w| ((w[1] - w[0]) / d - 1.0).abs() > 1e-6)
            {
                return Err(format!(
                    "irregular {name} spacing: {} to {} is not the grid's {d} m (a gap, or an irregular grid)",
                    w[0], w[1]
                ));
            }
            Ok((first, d, n))
        };
        let (x0, dx, nx) = axis(rows.iter().map(|r| r.1).collect(), "x_m")?;
        let (y0, dy, ny) = axis(rows.iter().map(|r| r.2).collect(), "y_m")?;
        if nx * ny > MAX_PROFILE_SAMPLES {
            return Err(format!(
                "{nx} × {ny} nodes: more than {MAX_PROFILE_SAMPLES}"
            ));
        }
        let mut z = vec![f64::NAN; nx * ny];
        for &(n, x, y, h) in &rows {
            let (ix, iy) = (
                ((x - x0) / dx).round() as usize,
                ((y - y0) / dy).round() as usize,
            );
            let cell = &mut z[iy * nx + ix];
            if !cell.is_nan() {
                return Err(format!("line {n}: node ({x}, {y}) given twice"));
            }
            *cell = h;
        }
        if let Some(k) = z.iter().position(|v| v.is_nan()) {
            return Err(format!(
                "node ({}, {}) is missing: a regular grid needs every node ({nx} × {ny})",
                x0 + (k % nx) as f64 * dx,
                y0 + (k / nx) as f64 * dy
            ));
        }
        Self::new((x0, y0), (dx, dy), (nx, ny), z)
    }
}

/// The compiled road profile.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RoadProfile {
    obstacles: Vec<ObstacleConfig>,
    tracks: Option<SampledTracks>,
    grid: Option<HeightGrid>,
}

impl RoadProfile {
    /// Compiles `[road]`; `dir` is the scenario's folder (for the heightfield's file). Errors
    /// name the field (a file's own errors name the file and line).
    pub fn compile(config: &RoadConfig, dir: &Path) -> Result<Self, ProfileError> {
        for (i, o) in config.obstacles.iter().enumerate() {
            o.validate(&format!("road.obstacles[{}]", i + 1))
                .map_err(ProfileError::Field)?;
        }
        let tracks = match &config.iso8608 {
            Some(c) => {
                c.validate().map_err(ProfileError::Field)?;
                Some(c.generate())
            }
            None => None,
        };
        let grid = match &config.heightfield {
            Some(h) => {
                if !h.origin_m.iter().all(|v| v.is_finite()) {
                    return Err(ProfileError::Field(FieldError::new(
                        "road.heightfield.origin_m",
                        format!("{:?}", h.origin_m),
                        "must be finite",
                    )));
                }
                let file = dir.join(&h.file);
                let text = std::fs::read_to_string(&file).map_err(|e| ProfileError::File {
                    file: file.clone(),
                    message: e.to_string(),
                })?;
                let is_crg = file
                    .extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("crg"));
                let grid = if is_crg {
                    crate::crg::read_crg(&text)
                } else {
                    HeightGrid::from_csv(&text)
                }
                .map_err(|message| ProfileError::File {
                    file: file.clone(),
                    message,
                })?;
                Some(grid.shifted(h.origin_m[0], h.origin_m[1]))
            }
            None => None,
        };
        Ok(Self {
            obstacles: config.obstacles.clone(),
            tracks,
            grid,
        })
    }

    /// A profile of one heightfield grid.
    pub fn of_grid(grid: HeightGrid) -> Self {
        Self {
            grid: Some(grid),
            ..Self::default()
        }
    }

    /// Whether there is nothing on the plane.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty() && self.tracks.is_none() && self.grid.is_none()
    }

    /// The height p(x, y) above the road plane, m: the sum of every part's.
    pub fn height_m(&self, x: f64, y: f64) -> f64 {
        let mut h: f64 = self.obstacles.iter().map(|o| o.height_m(x, y)).sum();
        if let Some(t) = &self.tracks {
            h += t.height_m(x, y);
        }
        if let Some(g) = &self.grid {
            h += g.height_m(x, y);
        }
        h
    }
}

/// Why a `[road]` table could not be compiled.
#[derive(Debug, Clone, PartialEq)]
pub enum ProfileError {
    /// A value of the scenario's `[road]` table.
    Field(FieldError),
    /// A heightfield file (unreadable, or not a valid grid).
    File {
        /// The file.
        file: PathBuf,
        /// What is wrong, with its line where there is one.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obstacles_have_their_shapes() {
        let o = |kind| ObstacleConfig {
            kind,
            x_m: 10.0,
            length_m: 2.0,
            height_m: 0.1,
            y_range_m: None,
        };
        assert!((o(ObstacleKind::HalfSineBump).height_m(11.0, 0.0) - 0.1).abs() < 1e-15);
        assert!(
            (o(ObstacleKind::HalfSineBump).height_m(10.5, 3.0) - 0.1 * 0.5_f64.sqrt()).abs()
                < 1e-15
        );
        assert_eq!(o(ObstacleKind::Cleat).height_m(10.1, 0.0), 0.1);
        assert_eq!(o(ObstacleKind::Pothole).height_m(11.9, 0.0), -0.1);
        assert!((o(ObstacleKind::SpeedHump).height_m(10.5, 0.0) - 0.075).abs() < 1e-15);
        assert_eq!(o(ObstacleKind::Cleat).height_m(9.99, 0.0), 0.0);
        let mut half = o(ObstacleKind::Cleat);
        half.y_range_m = Some([0.0, 2.0]);
        assert_eq!(
            (half.height_m(11.0, 1.0), half.height_m(11.0, -1.0)),
            (0.1, 0.0)
        );
    }

    #[test]
    fn iso8608_roads_have_their_class_psd_and_scale_by_two_per_class() {
        let road = |class: &str| Iso8608Config {
            class: class.into(),
            seed: 7,
            start_x_m: 0.0,
            length_m: 2000.0,
            wavelength_min_m: 0.1,
            wavelength_max_m: 100.0,
            tracks: Tracks::Correlated,
            track_spacing_m: 1.5,
        };
        let (c, d) = (road("C").generate(), road("D").generate());
        // Same phases: class D is exactly twice class C (PSD ×4).
        for (a, b) in c.left.iter().zip(&d.left).skip(1000).step_by(997) {
            assert!((b - 2.0 * a).abs() < 1e-12, "{a} {b}");
        }
        // The PSD of the samples against the class's over 0.05–2 cycle/m (away from the taper).
        let part = &c.left[400..c.left.len() - 400];
        let psd = crate::spectrum::welch_psd(part, c.dx_m, 4096);
        let (mut measured, mut class) = (0.0, 0.0);
        for (n, p) in psd.iter().filter(|(n, _)| (0.05..2.0).contains(n)) {
            measured += p;
            class += road("C").psd_m3(*n);
        }
        assert!(
            (measured / class - 1.0).abs() < 0.1,
            "{measured} vs {class}"
        );
        assert_eq!(road("C").gd_n0_m3(), Some(256e-6));
        assert!(road("I").validate().is_err());
    }

    #[test]
    fn grids_interpolate_bilinearly_and_refuse_gaps() {
        let text = "x_m,y_m,z_m\n0,0,0\n1,0,1\n0,1,2\n1,1,3\n";
        let g = HeightGrid::from_csv(text).unwrap_or_else(|e| panic!("{e}"));
        assert!((g.height_m(0.5, 0.5) - 1.5).abs() < 1e-15);
        assert_eq!(g.height_m(5.0, -3.0), 1.0);
        for (bad, says) in [
            ("x_m,y_m,z_m\n0,0,0\n1,0,1\n0,1,2\n", "missing"),
            ("x_m,y_m,z_m\n0,0,0\n1,0,NaN\n0,1,2\n1,1,3\n", "line 3"),
            (
                "x_m,y_m,z_m\n0,0,0\n1,0,1\n3,0,1\n0,1,2\n1,1,3\n3,1,3\n",
                "irregular",
            ),
            ("x,y,z\n", "header"),
        ] {
            match HeightGrid::from_csv(bad) {
                Err(e) => assert!(e.contains(says), "{e}"),
                Ok(_) => panic!("accepted {bad}"),
            }
        }
    }
}
