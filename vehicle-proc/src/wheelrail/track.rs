//! Track design line (tangents, circular curves, clothoid transitions, cant) with optional
//! irregularities, and the track-following reference frame.
//!
//! A [`TrackSpec`] lists segments in running order. Curvature is signed (positive: curving to
//! the left, as in [`TrackPoint`]); a curve's `cant_m` is the superelevation of its outer
//! rail over the rail-centre distance `rail_base_m`, so the cant angle is
//! `−sign(κ) asin(cant / rail_base)` in the contract's sign (positive: left rail higher).
//! A transition (clothoid) varies curvature and cant linearly from the end of the previous
//! segment to the start of the next one.
//!
//! **Irregularity placement.** The irregularity's own coordinate starts at the track coordinate
//! [`TrackSpec::irregularity_start_m`] (zero before it), and is faded in over its first
//! [`TrackSpec::irregularity_fade_in_m`] by the raised-cosine weight
//! `w(u) = ½ (1 − cos(π u / L_fade))` (u: distance past the start): value `w·r` and slope
//! `w·r' + w'·r`, both continuous, so a tangent run-in can precede the irregular section without
//! a step in alignment or level where the irregularity begins.

use super::geometry::{TrackGeometry, TrackPoint};
use super::irregularity::{Irregularity, IrregularityError, IrregularityParams};
use schemas::validate::{self, ConfigError, Validate, in_range, join, positive};
use serde::{Deserialize, Serialize};

/// One segment of the design line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Segment {
    /// Straight track.
    Tangent {
        /// Length, m.
        length_m: f64,
    },
    /// Circular curve; `radius_m` > 0 curves left, < 0 right.
    Curve {
        /// Length, m.
        length_m: f64,
        /// Radius, m: > 0 curves left, < 0 right.
        radius_m: f64,
        /// Cant (superelevation of the outer rail), m; default 0.
        #[serde(default)]
        cant_m: f64,
    },
    /// Clothoid: curvature and cant linear between the neighbouring segments.
    Transition {
        /// Length, m.
        length_m: f64,
    },
}

impl Segment {
    pub fn length_m(&self) -> f64 {
        match *self {
            Segment::Tangent { length_m }
            | Segment::Curve { length_m, .. }
            | Segment::Transition { length_m } => length_m,
        }
    }
}

/// Where the irregularities come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum IrregularitySource {
    /// Synthesised from a spectrum.
    Synthesised(IrregularityParams),
    /// A measured file (CSV by distance, see [`Irregularity::parse_csv`]), its values multiplied
    /// by `scale` (default 1).
    File {
        /// The CSV file (relative paths from the working directory of the run): column `s_m`
        /// (distance, increasing) and any of `alignment_mm`, `vertical_mm`, `cross_level_mm`,
        /// `gauge_mm` (or the same in m with `_m`); missing components are zero.
        path: String,
        /// Factor on every value, dimensionless (1: the file's own level).
        #[serde(default = "unit_scale")]
        scale: f64,
    },
}

fn unit_scale() -> f64 {
    1.0
}

/// The track of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct TrackSpec {
    /// The design line, segment after segment from the track's start.
    pub segments: Vec<Segment>,
    /// Distance between the rail centres used for cant, m (1.5 m, standard gauge practice).
    pub rail_base_m: f64,
    /// The irregularity; none when the scenario names none (not the straight track's default:
    /// the reference study's S-curve has no irregularities).
    #[serde(default)]
    pub irregularity: Option<IrregularitySource>,
    /// Track coordinate at which the irregularity's distance 0 lies, m (default 0: from the track's
    /// start). Before it the track has no irregularity (a run-in).
    pub irregularity_start_m: f64,
    /// Length over which the irregularity is faded in after `irregularity_start_m` by a
    /// raised-cosine weight, m (default 0: no fade; see the module docs).
    pub irregularity_fade_in_m: f64,
}

impl Default for TrackSpec {
    /// The reference study's straight-track scenario: the 800 m tangent with
    /// TB/T 3352 irregularities.
    fn default() -> Self {
        Self::straight(
            800.0,
            Some(IrregularitySource::Synthesised(
                IrregularityParams::default(),
            )),
        )
    }
}

impl TrackSpec {
    /// A tangent of `length_m`, optionally with irregularities.
    pub fn straight(length_m: f64, irregularity: Option<IrregularitySource>) -> Self {
        Self {
            segments: vec![Segment::Tangent { length_m }],
            rail_base_m: 1.5,
            irregularity,
            irregularity_start_m: 0.0,
            irregularity_fade_in_m: 0.0,
        }
    }

    /// A tangent run-in of `run_in_m` without irregularity followed by a tangent measured section
    /// of `measured_m` whose irregularity (realisation length `measured_m + fade_in_m`) starts
    /// `fade_in_m` before the section and is faded in over that length: the measured section
    /// carries the irregularity at full amplitude.
    pub fn run_in_and_measured(
        run_in_m: f64,
        measured_m: f64,
        fade_in_m: f64,
        irregularity: Option<IrregularitySource>,
    ) -> Self {
        Self {
            segments: vec![
                Segment::Tangent { length_m: run_in_m },
                Segment::Tangent {
                    length_m: measured_m,
                },
            ],
            rail_base_m: 1.5,
            irregularity,
            irregularity_start_m: run_in_m - fade_in_m,
            irregularity_fade_in_m: fade_in_m,
        }
    }

    /// The reference study's S-curve (turnout): two reverse curves of R 190 m without transitions
    /// or cant, 6 m tangent between, 120 m in all (so 57 m per curve; first curve to the left),
    /// with `lead_m` of tangent before and after for the vehicle to settle (an assumption of the
    /// scenario, not in the reference), no irregularities.
    pub fn s_curve(lead_m: f64) -> Self {
        Self {
            segments: vec![
                Segment::Tangent { length_m: lead_m },
                Segment::Curve {
                    length_m: 57.0,
                    radius_m: 190.0,
                    cant_m: 0.0,
                },
                Segment::Tangent { length_m: 6.0 },
                Segment::Curve {
                    length_m: 57.0,
                    radius_m: -190.0,
                    cant_m: 0.0,
                },
                Segment::Tangent { length_m: lead_m },
            ],
            rail_base_m: 1.5,
            irregularity: None,
            irregularity_start_m: 0.0,
            irregularity_fade_in_m: 0.0,
        }
    }
}

impl Validate for TrackSpec {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        if self.segments.is_empty() {
            return Err(ConfigError::new(
                join(path, "segments"),
                "[]",
                "needs at least one segment",
            ));
        }
        positive(path, "rail_base_m", self.rail_base_m)?;
        for (i, s) in self.segments.iter().enumerate() {
            let p = join(path, &format!("segments[{i}]"));
            positive(&p, "length_m", s.length_m())?;
            if let Segment::Curve {
                radius_m, cant_m, ..
            } = *s
            {
                if !(radius_m.is_finite() && radius_m.abs() >= 10.0) {
                    return Err(ConfigError::new(
                        join(&p, "radius_m"),
                        radius_m,
                        "must be finite with |R| >= 10 m",
                    ));
                }
                in_range(&p, "cant_m", cant_m, 0.0, 0.5 * self.rail_base_m)?;
            }
        }
        validate::non_negative(path, "irregularity_start_m", self.irregularity_start_m)?;
        validate::non_negative(path, "irregularity_fade_in_m", self.irregularity_fade_in_m)?;
        if let Some(IrregularitySource::Synthesised(ip)) = &self.irregularity {
            ip.validate(&join(path, "irregularity"))?;
        }
        Ok(())
    }
}

/// Piecewise-linear curvature/cant segment.
#[derive(Debug, Clone, Copy)]
struct Piece {
    s0: f64,
    len: f64,
    k0: f64,
    k1: f64,
    c0: f64,
    c1: f64,
}

/// A built track: design line + optional irregularities; implements [`TrackGeometry`].
#[derive(Debug, Clone)]
pub struct Track {
    pieces: Vec<Piece>,
    length_m: f64,
    irregularity: Option<Irregularity>,
    /// [`TrackSpec::irregularity_start_m`] and [`TrackSpec::irregularity_fade_in_m`], m.
    irregularity_start_m: f64,
    irregularity_fade_in_m: f64,
    /// Frame samples (x, y, heading) every `frame_step_m`.
    frame: Vec<(f64, f64, f64)>,
    frame_step_m: f64,
}

/// Position and orientation of the track centre line in the global frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackFrame {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    pub curvature_1_per_m: f64,
    pub cant_rad: f64,
}

impl Track {
    /// Builds the track; `base_dir` resolves a relative irregularity file path.
    pub fn build(
        spec: &TrackSpec,
        base_dir: Option<&std::path::Path>,
    ) -> Result<Self, IrregularityError> {
        spec.validate("track")?;
        let irregularity = match &spec.irregularity {
            None => None,
            Some(IrregularitySource::Synthesised(p)) => {
                Some(Irregularity::synthesize(p)?.scaled(p.scale))
            }
            Some(IrregularitySource::File { path, scale }) => {
                let full = match base_dir {
                    Some(d) => d.join(path),
                    None => std::path::PathBuf::from(path),
                };
                let text = std::fs::read_to_string(&full).map_err(|e| {
                    IrregularityError::Invalid(format!("cannot read {}: {e}", full.display()))
                })?;
                Some(Irregularity::parse_csv(&full.display().to_string(), &text)?.scaled(*scale))
            }
        };
        Ok(Self::from_design(spec, irregularity))
    }

    /// Builds from a validated spec and an already-loaded irregularity.
    pub fn from_design(spec: &TrackSpec, irregularity: Option<Irregularity>) -> Self {
        let kc = |s: &Segment| -> Option<(f64, f64)> {
            match *s {
                Segment::Tangent { .. } => Some((0.0, 0.0)),
                Segment::Curve {
                    radius_m, cant_m, ..
                } => Some((
                    1.0 / radius_m,
                    -radius_m.signum() * (cant_m / spec.rail_base_m).clamp(-1.0, 1.0).asin(),
                )),
                Segment::Transition { .. } => None,
            }
        };
        let mut pieces = Vec::with_capacity(spec.segments.len());
        let mut s0 = 0.0;
        for (i, seg) in spec.segments.iter().enumerate() {
            let len = seg.length_m();
            let (k0, k1, c0, c1) = match kc(seg) {
                Some((k, c)) => (k, k, c, c),
                None => {
                    let prev = spec.segments[..i]
                        .iter()
                        .rev()
                        .find_map(kc)
                        .unwrap_or((0.0, 0.0));
                    let next = spec.segments[i + 1..]
                        .iter()
                        .find_map(kc)
                        .unwrap_or((0.0, 0.0));
                    (prev.0, next.0, prev.1, next.1)
                }
            };
            pieces.push(Piece {
                s0,
                len,
                k0,
                k1,
                c0,
                c1,
            });
            s0 += len;
        }
        let length_m = s0;
        // integrate the frame (heading exact per piece, position by the midpoint rule on 0.05 m)
        let step = 0.05;
        let n = (length_m / step).ceil() as usize + 1;
        let mut frame = Vec::with_capacity(n);
        let (mut x, mut y) = (0.0, 0.0);
        let heading = |pieces: &[Piece], s: f64| -> f64 {
            let mut h = 0.0;
            for p in pieces {
                if s >= p.s0 + p.len {
                    h += 0.5 * (p.k0 + p.k1) * p.len;
                } else {
                    let u = (s - p.s0).max(0.0);
                    h += p.k0 * u + 0.5 * (p.k1 - p.k0) / p.len * u * u;
                    break;
                }
            }
            h
        };
        for i in 0..n {
            let s = i as f64 * step;
            frame.push((x, y, heading(&pieces, s)));
            let hm = heading(&pieces, s + 0.5 * step);
            x += step * hm.cos();
            y += step * hm.sin();
        }
        Self {
            pieces,
            length_m,
            irregularity,
            irregularity_start_m: spec.irregularity_start_m,
            irregularity_fade_in_m: spec.irregularity_fade_in_m,
            frame,
            frame_step_m: step,
        }
    }

    fn piece(&self, s: f64) -> &Piece {
        let i = self.pieces.partition_point(|p| p.s0 <= s).saturating_sub(1);
        &self.pieces[i.min(self.pieces.len() - 1)]
    }

    /// The track-following reference frame at distance `s_m`.
    pub fn frame(&self, s_m: f64) -> TrackFrame {
        let s = s_m.clamp(0.0, self.length_m);
        let u = s / self.frame_step_m;
        let i = (u as usize).min(self.frame.len() - 2);
        let f = u - i as f64;
        let (a, b) = (self.frame[i], self.frame[i + 1]);
        let tp = self.at(s);
        TrackFrame {
            x_m: a.0 + f * (b.0 - a.0),
            y_m: a.1 + f * (b.1 - a.1),
            heading_rad: a.2 + f * (b.2 - a.2),
            curvature_1_per_m: tp.curvature_1_per_m,
            cant_rad: tp.cant_rad,
        }
    }

    pub fn irregularity(&self) -> Option<&Irregularity> {
        self.irregularity.as_ref()
    }

    /// Fade-in weight of the irregularity and its derivative d/ds at track coordinate `s_m`
    /// (module docs): 0 before the start, raised cosine over the fade length, 1 after.
    pub fn irregularity_weight(&self, s_m: f64) -> (f64, f64) {
        let u = s_m - self.irregularity_start_m;
        let l = self.irregularity_fade_in_m;
        if u >= l {
            (1.0, 0.0)
        } else if u <= 0.0 {
            (0.0, 0.0)
        } else {
            let a = std::f64::consts::PI / l;
            (0.5 * (1.0 - (a * u).cos()), 0.5 * a * (a * u).sin())
        }
    }
}

impl TrackGeometry for Track {
    fn at(&self, s_m: f64) -> TrackPoint {
        let p = self.piece(s_m);
        let u = ((s_m - p.s0) / p.len).clamp(0.0, 1.0);
        let mut tp = TrackPoint {
            curvature_1_per_m: p.k0 + u * (p.k1 - p.k0),
            cant_rad: p.c0 + u * (p.c1 - p.c0),
            curvature_rate_1_per_m2: if s_m >= p.s0 && s_m <= p.s0 + p.len {
                (p.k1 - p.k0) / p.len
            } else {
                0.0
            },
            ..TrackPoint::default()
        };
        if let Some(irr) = &self.irregularity {
            let (w, dw) = self.irregularity_weight(s_m);
            let u = s_m - self.irregularity_start_m;
            let at = |c: usize| {
                let (r, dr) = irr.value_slope(c, u);
                (w * r, w * dr + dw * r)
            };
            let (a, da) = at(0);
            let (v, dv) = at(1);
            let (c, dc) = at(2);
            let (g, dg) = at(3);
            tp.alignment_m = a;
            tp.alignment_slope = da;
            tp.vertical_m = v;
            tp.vertical_slope = dv;
            tp.cross_level_m = c;
            tp.cross_level_slope = dc;
            tp.gauge_m = g;
            tp.gauge_slope = dg;
        }
        tp
    }

    fn length_m(&self) -> f64 {
        self.length_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference study's S-curve: 120 m between the tangents, curvature ±1/190 with a 6 m
    /// tangent between; the heading after the first curve is 57/190 rad and returns to zero
    /// after the second (closed form of a circular arc), and the lateral offset of the
    /// frame matches the arc geometry R (1 − cos θ).
    #[test]
    fn s_curve_geometry() {
        let t = Track::build(&TrackSpec::s_curve(20.0), None).unwrap();
        assert!((t.length_m() - 160.0).abs() < 1e-12);
        assert!((t.at(50.0).curvature_1_per_m - 1.0 / 190.0).abs() < 1e-15);
        assert_eq!(t.at(80.0).curvature_1_per_m, 0.0);
        assert!((t.at(100.0).curvature_1_per_m + 1.0 / 190.0).abs() < 1e-15);
        let th = 57.0 / 190.0;
        let f = t.frame(77.0);
        assert!((f.heading_rad - th).abs() < 1e-9);
        assert!((f.y_m - 190.0 * (1.0 - th.cos())).abs() < 1e-4, "{}", f.y_m);
        assert!((f.x_m - (20.0 + 190.0 * th.sin())).abs() < 1e-4);
        assert!(t.frame(160.0).heading_rad.abs() < 1e-9);
        assert_eq!(t.at(50.0).alignment_m, 0.0);
    }

    /// A clothoid between a tangent and a canted curve ramps curvature and cant linearly:
    /// heading at the end of the transition is L κ / 2 (closed form), the curvature rate is
    /// κ / L, and the cant angle of a left curve is negative (outer, right rail higher).
    #[test]
    fn transitions_and_cant() {
        let spec = TrackSpec {
            segments: vec![
                Segment::Tangent { length_m: 10.0 },
                Segment::Transition { length_m: 40.0 },
                Segment::Curve {
                    length_m: 100.0,
                    radius_m: 1000.0,
                    cant_m: 0.15,
                },
                Segment::Transition { length_m: 40.0 },
                Segment::Tangent { length_m: 10.0 },
            ],
            rail_base_m: 1.5,
            irregularity: None,
            irregularity_start_m: 0.0,
            irregularity_fade_in_m: 0.0,
        };
        let t = Track::build(&spec, None).unwrap();
        let p = t.at(30.0);
        assert!((p.curvature_1_per_m - 0.5e-3).abs() < 1e-12);
        assert!((p.curvature_rate_1_per_m2 - 1e-3 / 40.0).abs() < 1e-15);
        let full = -(0.1f64).asin();
        assert!((p.cant_rad - 0.5 * full).abs() < 1e-12);
        assert!((t.at(100.0).cant_rad - full).abs() < 1e-12);
        assert!((t.frame(50.0).heading_rad - 40.0 * 1e-3 / 2.0).abs() < 1e-9);
        assert!((t.frame(200.0).heading_rad - (40.0e-3 + 0.1)).abs() < 1e-9);
        assert!(t.at(170.0).curvature_rate_1_per_m2 < 0.0);
    }

    /// Irregularities reach the vehicle through `at` with their slopes; bad specs are errors
    /// naming the field; the spec round-trips through TOML.
    #[test]
    fn irregular_straight_track_and_validation() {
        let spec = TrackSpec::default();
        let t = Track::build(&spec, None).unwrap();
        let irr = t.irregularity().unwrap();
        let p = t.at(123.4);
        assert_eq!(
            (p.alignment_m, p.alignment_slope),
            irr.value_slope(0, 123.4)
        );
        assert_ne!(p.vertical_m, 0.0);
        let text = toml::to_string(&spec).unwrap();
        let back: TrackSpec = toml::from_str(&text).unwrap();
        assert_eq!(back, spec);
        let bad = TrackSpec {
            segments: vec![Segment::Curve {
                length_m: 10.0,
                radius_m: 1.0,
                cant_m: 0.0,
            }],
            ..TrackSpec::default()
        };
        assert!(
            bad.validate("track")
                .unwrap_err()
                .to_string()
                .contains("segments[0].radius_m")
        );
        assert!(toml::from_str::<TrackSpec>("rail_base = 1.5").is_err());
    }

    /// Run-in placement (module docs): no irregularity on the run-in, the raised-cosine weight
    /// ½(1 − cos(π u/L)) over the fade (checked at its quarter, half and end points against the
    /// closed form), the unweighted realisation (shifted by the start) on the measured section,
    /// and value and slope continuous where the irregularity begins and where the fade ends
    /// (the slope also against a central difference of the value inside the fade).
    #[test]
    fn run_in_then_faded_irregularity() {
        let ip = IrregularityParams {
            length_m: 850.0,
            ..IrregularityParams::default()
        };
        let spec = TrackSpec::run_in_and_measured(
            200.0,
            800.0,
            50.0,
            Some(IrregularitySource::Synthesised(ip)),
        );
        assert_eq!(
            (spec.irregularity_start_m, spec.irregularity_fade_in_m),
            (150.0, 50.0)
        );
        let t = Track::build(&spec, None).unwrap();
        assert_eq!(t.length_m(), 1000.0);
        let irr = t.irregularity().unwrap().clone();
        for s in [0.0, 75.0, 149.999] {
            let p = t.at(s);
            assert_eq!(
                (
                    p.alignment_m,
                    p.alignment_slope,
                    p.vertical_m,
                    p.cross_level_m,
                    p.gauge_m
                ),
                (0.0, 0.0, 0.0, 0.0, 0.0),
                "s = {s}"
            );
        }
        for (u, w) in [
            (12.5, 0.5 * (1.0 - (std::f64::consts::PI / 4.0).cos())),
            (25.0, 0.5),
            (50.0, 1.0),
        ] {
            let p = t.at(150.0 + u);
            assert!(
                (p.alignment_m - w * irr.value_slope(0, u).0).abs() < 1e-15,
                "u = {u}"
            );
            assert!(
                (p.vertical_m - w * irr.value_slope(1, u).0).abs() < 1e-15,
                "u = {u}"
            );
        }
        for s in [200.0, 431.3, 999.0] {
            let p = t.at(s);
            assert_eq!(
                (p.alignment_m, p.alignment_slope),
                irr.value_slope(0, s - 150.0)
            );
            assert_eq!(
                (p.cross_level_m, p.cross_level_slope),
                irr.value_slope(2, s - 150.0)
            );
        }
        // Continuity at the start and at the fade's end.
        for s in [150.0, 200.0] {
            let (a, b) = (t.at(s - 1e-7), t.at(s + 1e-7));
            assert!(
                (a.alignment_m - b.alignment_m).abs() < 1e-9
                    && (a.alignment_slope - b.alignment_slope).abs() < 1e-7,
                "s = {s}"
            );
        }
        let h = 1e-5;
        for s in [151.0, 170.3, 199.0] {
            let d = (t.at(s + h).vertical_m - t.at(s - h).vertical_m) / (2.0 * h);
            assert!(
                (d - t.at(s).vertical_slope).abs() < 1e-7 * (1.0 + d.abs()),
                "s = {s}: {d} vs {}",
                t.at(s).vertical_slope
            );
        }
        let bad = TrackSpec {
            irregularity_fade_in_m: -1.0,
            ..spec
        };
        assert!(
            bad.validate("track")
                .unwrap_err()
                .to_string()
                .contains("irregularity_fade_in_m")
        );
    }
}
