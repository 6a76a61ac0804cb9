//! Planar regions of the ground, for friction maps: which patch of road a tyre is on.

use evsim_vehicle::FieldError;
use serde::{Deserialize, Deserializer, Serialize};

/// A region of the ground plane, in world coordinates. In TOML an externally tagged table,
/// e.g. `region = { half_plane = { point_m = [0, 0], normal = [0, -1] } }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Region {
    /// The side of a line the normal points into: { point_m = [x, y], normal = [nx, ny] }.
    /// Closed: the line itself is inside.
    HalfPlane {
        /// A point on the boundary line, m.
        #[serde(deserialize_with = "xy")]
        point_m: [f64; 2],
        /// Direction into the region (any non-zero length).
        #[serde(deserialize_with = "xy")]
        normal: [f64; 2],
    },
    /// Axis-aligned rectangle { min_m = [x, y], max_m = [x, y] }, half-open
    /// [min_x, max_x) × [min_y, max_y), so rectangles that share an edge do not overlap.
    Rectangle {
        /// Lower-left corner, m.
        #[serde(deserialize_with = "xy")]
        min_m: [f64; 2],
        /// Upper-right corner, m (each coordinate greater than min_m's).
        #[serde(deserialize_with = "xy")]
        max_m: [f64; 2],
    },
    /// Simple polygon, vertices in order (either orientation), at least 3. Inside by the
    /// crossing rule with the same half-open boundary as a rectangle (a point on an edge
    /// shared by two polygons is in exactly one of them).
    Polygon {
        /// Vertices, m; the last joins the first.
        #[serde(deserialize_with = "xy_list")]
        vertices_m: Vec<[f64; 2]>,
    },
}

/// `[x, y]` from a list of exactly two numbers (a fixed-size array would let TOML's
/// `[x, y, z]` through with z ignored).
fn to_xy<E: serde::de::Error>(v: &[f64]) -> Result<[f64; 2], E> {
    match *v {
        [x, y] => Ok([x, y]),
        _ => Err(E::custom(format!(
            "expected [x, y], found {} numbers",
            v.len()
        ))),
    }
}

fn xy<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    to_xy(&Vec::<f64>::deserialize(d)?)
}

fn xy_list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    Vec::<Vec<f64>>::deserialize(d)?
        .iter()
        .map(|v| to_xy(v))
        .collect()
}

fn check_finite(field: &str, p: [f64; 2]) -> Result<(), FieldError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(FieldError::new(
            field,
            format!("[{}, {}]", p[0], p[1]),
            "must be finite",
        ))
    }
}

impl Region {
    /// Checks the numbers; `field` is the region's dotted path, e.g. `friction.windows[1].region`.
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        match self {
            Self::HalfPlane { point_m, normal } => {
                check_finite(&format!("{field}.half_plane.point_m"), *point_m)?;
                let f = format!("{field}.half_plane.normal");
                check_finite(&f, *normal)?;
                if normal[0] == 0.0 && normal[1] == 0.0 {
                    return Err(FieldError::new(f, "[0, 0]", "must be non-zero"));
                }
            }
            Self::Rectangle { min_m, max_m } => {
                check_finite(&format!("{field}.rectangle.min_m"), *min_m)?;
                let f = format!("{field}.rectangle.max_m");
                check_finite(&f, *max_m)?;
                if !(max_m[0] > min_m[0] && max_m[1] > min_m[1]) {
                    return Err(FieldError::new(
                        f,
                        format!("[{}, {}]", max_m[0], max_m[1]),
                        format!(
                            "must exceed min_m = [{}, {}] in both x and y",
                            min_m[0], min_m[1]
                        ),
                    ));
                }
            }
            Self::Polygon { vertices_m } => {
                let f = format!("{field}.polygon.vertices_m");
                if vertices_m.len() < 3 {
                    return Err(FieldError::new(
                        f,
                        format!("{} vertices", vertices_m.len()),
                        "at least 3 vertices are needed",
                    ));
                }
                for (i, v) in vertices_m.iter().enumerate() {
                    check_finite(&format!("{f}[{}]", i + 1), *v)?;
                }
                if polygon_area_m2(vertices_m) == 0.0 {
                    return Err(FieldError::new(
                        f,
                        "zero area",
                        "the vertices must enclose an area",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether the point (x, y) is in the region (boundaries as documented on each variant).
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        match self {
            Self::HalfPlane { point_m, normal } => {
                (x_m - point_m[0]) * normal[0] + (y_m - point_m[1]) * normal[1] >= 0.0
            }
            Self::Rectangle { min_m, max_m } => {
                x_m >= min_m[0] && x_m < max_m[0] && y_m >= min_m[1] && y_m < max_m[1]
            }
            Self::Polygon { vertices_m } => {
                // Crossings of the ray from (x, y) towards +x; an edge counts when it spans y
                // half-openly (one end above, the other at or below).
                let mut inside = false;
                let mut j = vertices_m.len().wrapping_sub(1);
                for (i, a) in vertices_m.iter().enumerate() {
                    if let Some(b) = vertices_m.get(j)
                        && (a[1] > y_m) != (b[1] > y_m)
                    {
                        let x_cross = a[0] + (y_m - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                        if x_m < x_cross {
                            inside = !inside;
                        }
                    }
                    j = i;
                }
                inside
            }
        }
    }
}

/// Signed area of a polygon (shoelace), m², positive counter-clockwise.
fn polygon_area_m2(vertices_m: &[[f64; 2]]) -> f64 {
    let n = vertices_m.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (vertices_m[i], vertices_m[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct Holder {
        region: Region,
    }

    fn parse(text: &str) -> Region {
        match toml::from_str::<Holder>(text) {
            Ok(h) => h.region,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn each_variant_reads_from_toml() {
        assert_eq!(
            parse("region = { half_plane = { point_m = [0, 0], normal = [0, -1] } }"),
            Region::HalfPlane {
                point_m: [0.0, 0.0],
                normal: [0.0, -1.0]
            }
        );
        assert_eq!(
            parse("[region.rectangle]\nmin_m = [-1.5, 0]\nmax_m = [10, 3.5]\n"),
            Region::Rectangle {
                min_m: [-1.5, 0.0],
                max_m: [10.0, 3.5]
            }
        );
        assert_eq!(
            parse("region = { polygon = { vertices_m = [[0, 0], [1, 0], [0, 1]] } }"),
            Region::Polygon {
                vertices_m: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
            }
        );
        for bad in [
            "region = { half_plane = { point_m = [0, 0], normal = [0, -1], extra = 1 } }",
            "region = { circle = { radius_m = 1 } }",
            "region = { rectangle = { min_m = [0, 0, 0], max_m = [1, 1] } }",
            "region = { polygon = { vertices_m = [[0, 0], [1, 0], [0]] } }",
        ] {
            assert!(toml::from_str::<Holder>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn half_plane_and_rectangle_contain() {
        // y <= 2: the normal points to −y.
        let h = Region::HalfPlane {
            point_m: [5.0, 2.0],
            normal: [0.0, -3.0],
        };
        assert!(h.contains(-100.0, 1.9) && h.contains(0.0, 2.0) && !h.contains(0.0, 2.1));
        // A diagonal one: x + y >= 1.
        let d = Region::HalfPlane {
            point_m: [1.0, 0.0],
            normal: [1.0, 1.0],
        };
        assert!(d.contains(0.6, 0.6) && !d.contains(0.4, 0.4));
        let r = Region::Rectangle {
            min_m: [0.0, -1.0],
            max_m: [2.0, 1.0],
        };
        assert!(r.contains(1.0, 0.0) && r.contains(0.0, -1.0));
        assert!(
            !r.contains(2.0, 0.0)
                && !r.contains(1.0, 1.0)
                && !r.contains(-0.1, 0.0)
                && !r.contains(1.0, 5.0)
        );
    }

    #[test]
    fn concave_polygon_contains() {
        // An L: the 2 × 2 square with its upper-right 1 × 1 quarter cut away, clockwise.
        let l = Region::Polygon {
            vertices_m: vec![
                [0.0, 0.0],
                [0.0, 2.0],
                [1.0, 2.0],
                [1.0, 1.0],
                [2.0, 1.0],
                [2.0, 0.0],
            ],
        };
        for (x, y) in [
            (0.5, 0.5),
            (1.5, 0.5),
            (0.5, 1.5),
            (0.01, 1.99),
            (1.99, 0.01),
        ] {
            assert!(l.contains(x, y), "({x}, {y}) should be inside");
        }
        for (x, y) in [
            (1.5, 1.5),
            (1.01, 1.01),
            (2.5, 0.5),
            (-0.5, 0.5),
            (0.5, 2.5),
            (0.5, -0.1),
        ] {
            assert!(!l.contains(x, y), "({x}, {y}) should be outside");
        }
        // The same square as a polygon and a rectangle agree on the boundary.
        let square = Region::Polygon {
            vertices_m: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        };
        let rect = Region::Rectangle {
            min_m: [0.0, 0.0],
            max_m: [1.0, 1.0],
        };
        for (x, y) in [(0.0, 0.5), (1.0, 0.5), (0.5, 0.0), (0.5, 1.0), (0.5, 0.5)] {
            assert_eq!(square.contains(x, y), rect.contains(x, y), "({x}, {y})");
        }
    }

    #[test]
    fn validation_names_the_field() {
        let err = |r: Region| match r.validate("friction.windows[1].region") {
            Ok(()) => panic!("accepted {r:?}"),
            Err(e) => e.field,
        };
        assert_eq!(
            err(Region::HalfPlane {
                point_m: [0.0, 0.0],
                normal: [0.0, 0.0]
            }),
            "friction.windows[1].region.half_plane.normal"
        );
        assert_eq!(
            err(Region::HalfPlane {
                point_m: [f64::NAN, 0.0],
                normal: [0.0, 1.0]
            }),
            "friction.windows[1].region.half_plane.point_m"
        );
        assert_eq!(
            err(Region::Rectangle {
                min_m: [0.0, 0.0],
                max_m: [1.0, 0.0]
            }),
            "friction.windows[1].region.rectangle.max_m"
        );
        assert_eq!(
            err(Region::Polygon {
                vertices_m: vec![[0.0, 0.0], [1.0, 0.0]]
            }),
            "friction.windows[1].region.polygon.vertices_m"
        );
        assert_eq!(
            err(Region::Polygon {
                vertices_m: vec![[0.0, 0.0], [1.0, f64::INFINITY], [0.0, 1.0]]
            }),
            "friction.windows[1].region.polygon.vertices_m[2]"
        );
        assert_eq!(
            err(Region::Polygon {
                vertices_m: vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]
            }),
            "friction.windows[1].region.polygon.vertices_m"
        );
        assert!(
            Region::Polygon {
                vertices_m: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
            }
            .validate("r")
            .is_ok()
        );
    }
}
