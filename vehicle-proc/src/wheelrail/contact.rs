//! Contact geometry of a rigid wheelset on two rails from real profiles, precomputed into a
//! lookup table over the wheelset's lateral displacement.
//!
//! For each lateral displacement `y` the wheelset is rolled (angle φ, positive raising the left
//! wheel) and lowered until both wheels touch their rails: the minimum vertical gap between
//! each wheel and its rail is zero on both sides. The contact point is where that gap is
//! smallest; a second local minimum of the gap more than 1 mm away on the wheel is reported as
//! the secondary contact and its gap (zero gap = two-point contact, typically tread + flange
//! root). Contact angles come from the wheel profile slope plus the roll, rolling radii from
//! the wheel profile, Hertz semi-axes from the principal relative curvatures at the contact
//! (wheel profile and rail profile curvature laterally, `cos γ / r` of the wheel in the
//! rolling direction, straight rail). The wheelset yaw angle is not a table parameter: its
//! effect on the contact geometry (contact-point lead) is second order at the yaw angles of a
//! running locomotive (< 5 mrad) and is neglected.
//!
//! Wheelset placement (profile coordinates, see [`super::profile`]): a wheel-profile point at
//! `y_w` lies at `flange_back/2 + (y_w − wheel_inner_face_y)` from the wheelset centre; a
//! rail-profile point at `y_r` at `gauge/2 + (y_r − y_gauge_point)` from the track centre, the
//! gauge point being the rail's gauge-side point `gauge_measuring_depth` below its highest
//! point.

use super::geometry::{ContactGeometry, WheelContact, WheelsetGeometry};
use super::profile::Profile;
use schemas::validate::{ConfigError, Validate, in_range, positive};
use serde::{Deserialize, Serialize};

/// Wheelset and track parameters of the contact table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct WheelsetParams {
    /// Track gauge, m (ASSUMED: a typical value for 200 km/h Bo'-Bo' locomotives: 1435 mm).
    pub track_gauge_m: f64,
    /// Flange-back (back-to-back) distance of the wheelset, m (ASSUMED: a typical value for
    /// 200 km/h Bo'-Bo' locomotives: 1353 mm, Chinese practice; the Manchester benchmark uses
    /// 1360 mm).
    pub flange_back_m: f64,
    /// Nominal rolling radius (at the profile's y = 0, z = 0), m (reference locomotive: 0.625 m).
    pub nominal_radius_m: f64,
    /// Rotation applied to the rail profiles as read (toward the track centre), rad. 0 for
    /// profiles already canted, such as the shipped UIC60 file (its header says "already
    /// canted" 1:40); atan(1/40) = 0.024995 rad for an upright profile laid at 1:40.
    pub rail_rotation_rad: f64,
    /// Depth below the rail top at which the gauge is measured, m (EN 13848-1: 14 mm).
    pub gauge_measuring_depth_m: f64,
    /// Lateral position of the wheel's inner (flange-back) face in wheel-profile coordinates, m
    /// (S1002 and its derivatives: the tread datum is 70 mm from the inner face, so −0.070).
    pub wheel_inner_face_y_m: f64,
    /// Young's modulus of wheel and rail steel, Pa (2.1e11, typical rail steel).
    pub young_modulus_pa: f64,
    /// Poisson's ratio of wheel and rail steel (0.28, as in the issue).
    pub poisson_ratio: f64,
    /// Half range of the table in lateral displacement, m (12 mm: beyond flange contact at
    /// the 1353 mm flange back, whose flangeway clearance is about 8.5 mm).
    pub y_range_m: f64,
    /// Table step in lateral displacement, m (0.05 mm).
    pub y_step_m: f64,
    /// Resampling step of the profiles, m (0.02 mm).
    pub profile_step_m: f64,
}

impl Default for WheelsetParams {
    fn default() -> Self {
        Self {
            track_gauge_m: 1.435,
            flange_back_m: 1.353,
            nominal_radius_m: 0.625,
            rail_rotation_rad: 0.0,
            gauge_measuring_depth_m: 0.014,
            wheel_inner_face_y_m: -0.070,
            young_modulus_pa: 2.1e11,
            poisson_ratio: 0.28,
            y_range_m: 0.012,
            y_step_m: 5e-5,
            profile_step_m: 2e-5,
        }
    }
}

impl Validate for WheelsetParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        in_range(path, "track_gauge_m", self.track_gauge_m, 0.5, 2.0)?;
        in_range(
            path,
            "flange_back_m",
            self.flange_back_m,
            0.4,
            self.track_gauge_m,
        )?;
        in_range(path, "nominal_radius_m", self.nominal_radius_m, 0.1, 2.0)?;
        in_range(path, "rail_rotation_rad", self.rail_rotation_rad, -0.2, 0.2)?;
        in_range(
            path,
            "gauge_measuring_depth_m",
            self.gauge_measuring_depth_m,
            0.0,
            0.05,
        )?;
        in_range(
            path,
            "wheel_inner_face_y_m",
            self.wheel_inner_face_y_m,
            -0.2,
            0.0,
        )?;
        positive(path, "young_modulus_pa", self.young_modulus_pa)?;
        in_range(path, "poisson_ratio", self.poisson_ratio, 0.0, 0.5)?;
        in_range(path, "y_range_m", self.y_range_m, 1e-4, 0.03)?;
        in_range(path, "y_step_m", self.y_step_m, 1e-6, self.y_range_m)?;
        in_range(path, "profile_step_m", self.profile_step_m, 1e-6, 1e-3)?;
        Ok(())
    }
}

/// Errors of building a contact table.
#[derive(Debug, thiserror::Error)]
pub enum ContactError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{0}")]
    Geometry(String),
}

/// A profile resampled on a uniform lateral grid: height, slope dz/dy and curvature.
#[derive(Debug, Clone)]
struct Grid {
    y0: f64,
    h: f64,
    z: Vec<f64>,
    dz: Vec<f64>,
    k: Vec<f64>,
}

impl Grid {
    /// Resamples through a chord-length parametric cubic spline (handles steep flanks).
    fn from_profile(p: &Profile, h: f64, rotation_rad: f64) -> Result<Self, ContactError> {
        let (s, c) = rotation_rad.sin_cos();
        // rotation toward the track centre (y < 0): a field-side point rises (z decreases)
        let pts: Vec<(f64, f64)> = p
            .y_m
            .iter()
            .zip(&p.z_m)
            .map(|(&y, &z)| (c * y + s * z, -s * y + c * z))
            .collect();
        let mut t = vec![0.0];
        for w in pts.windows(2) {
            let d = ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt();
            t.push(t.last().copied().unwrap_or(0.0) + d.max(1e-12));
        }
        let ys: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let zs: Vec<f64> = pts.iter().map(|p| p.1).collect();
        let sy = super::hertz::CubicSpline::new(&t, &ys);
        let sz = super::hertz::CubicSpline::new(&t, &zs);
        let total = *t.last().unwrap_or(&0.0);
        let ds = (h / 4.0).min(total / 1000.0);
        let n_dense = (total / ds).ceil() as usize + 1;
        // dense samples (y, z, slope, curvature), y kept increasing
        let mut dense: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(n_dense);
        for i in 0..n_dense {
            let tt = (i as f64 * ds).min(total);
            let (y, y1, y2) = sy.eval(tt);
            let (z, z1, z2) = sz.eval(tt);
            let speed2 = y1 * y1 + z1 * z1;
            let slope = if y1.abs() > 1e-9 {
                z1 / y1
            } else {
                z1.signum() * 1e9
            };
            let kappa = (y1 * z2 - z1 * y2) / speed2.powf(1.5);
            if dense.last().is_none_or(|d| y > d.0) {
                dense.push((y, z, slope, kappa));
            }
        }
        if dense.len() < 4 {
            return Err(ContactError::Geometry(format!(
                "profile {} too short",
                p.name
            )));
        }
        let y0 = dense[0].0;
        let y1 = dense[dense.len() - 1].0;
        let n = ((y1 - y0) / h).floor() as usize + 1;
        let (mut z, mut dz, mut k) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let mut j = 0;
        for i in 0..n {
            let y = y0 + i as f64 * h;
            while j + 2 < dense.len() && dense[j + 1].0 < y {
                j += 1;
            }
            let (a, b) = (dense[j], dense[j + 1]);
            let f = ((y - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
            z.push(a.1 + f * (b.1 - a.1));
            dz.push(a.2 + f * (b.2 - a.2));
            k.push(a.3 + f * (b.3 - a.3));
        }
        Ok(Self { y0, h, z, dz, k })
    }

    /// Linear interpolation of (z, dz, k) at `y` (None outside the grid).
    #[inline]
    fn at(&self, y: f64) -> Option<(f64, f64, f64)> {
        let u = (y - self.y0) / self.h;
        if !(u >= 0.0) {
            return None;
        }
        let i = u as usize;
        if i + 1 >= self.z.len() {
            return None;
        }
        let f = u - i as f64;
        Some((
            self.z[i] + f * (self.z[i + 1] - self.z[i]),
            self.dz[i] + f * (self.dz[i + 1] - self.dz[i]),
            self.k[i] + f * (self.k[i + 1] - self.k[i]),
        ))
    }

    #[inline]
    fn z_at(&self, y: f64) -> Option<f64> {
        let u = (y - self.y0) / self.h;
        if !(u >= 0.0) {
            return None;
        }
        let i = u as usize;
        if i + 1 >= self.z.len() {
            return None;
        }
        let f = u - i as f64;
        Some(self.z[i] + f * (self.z[i + 1] - self.z[i]))
    }
}

/// One side of the wheelset: its wheel and rail, placed laterally.
#[derive(Debug, Clone)]
struct Side {
    wheel: Grid,
    rail: Grid,
    /// Lateral distance of wheel-profile y = 0 from the wheelset centre, m.
    wheel_offset_m: f64,
    /// Lateral distance of rail-profile y = 0 from the track centre, m.
    rail_offset_m: f64,
    wheel_profile: Profile,
}

/// Result of the gap minimisation on one side.
#[derive(Debug, Clone, Copy)]
struct SideContact {
    gap_m: f64,
    /// fractional index into the wheel grid
    u: f64,
    second_gap_m: f64,
    second_u: f64,
}

impl Side {
    /// Minimum vertical gap over the wheel for displacement `y`, roll (sin, cos), `sign` = +1
    /// for the left wheel, −1 for the right; the centre is at the nominal height r0.
    fn gap(&self, y: f64, sn: f64, cs: f64, sign: f64, r0: f64, want_second: bool) -> SideContact {
        let w = &self.wheel;
        let mut best = (f64::INFINITY, 0usize);
        let n = w.z.len();
        let mut gaps = if want_second {
            Vec::with_capacity(n)
        } else {
            Vec::new()
        };
        for j in 0..n {
            let l = self.wheel_offset_m + w.y0 + j as f64 * w.h;
            let zc = -(r0 + w.z[j]);
            let p = sign * cs * l - sn * zc + y;
            let q = sign * sn * l + cs * zc + r0;
            let yr = sign * p - self.rail_offset_m;
            let g = match self.rail.z_at(yr) {
                Some(zr) => q + zr,
                None => f64::INFINITY,
            };
            if want_second {
                gaps.push(g);
            }
            if g < best.0 {
                best = (g, j);
            }
        }
        let (g0, j) = best;
        // parabolic refinement
        let mut u = j as f64;
        let mut gap = g0;
        if want_second && j > 0 && j + 1 < n && gaps[j - 1].is_finite() && gaps[j + 1].is_finite() {
            let (a, b, c) = (gaps[j - 1], gaps[j], gaps[j + 1]);
            let d = a - 2.0 * b + c;
            if d > 0.0 {
                let off = (0.5 * (a - c) / d).clamp(-0.5, 0.5);
                u += off;
                gap = b - 0.25 * (a - c) * off;
            }
        }
        let mut second = (f64::INFINITY, u);
        if want_second {
            let sep = (1e-3 / w.h).ceil() as usize;
            for k in 1..n.saturating_sub(1) {
                let g = gaps[k];
                if g.is_finite()
                    && g <= gaps[k - 1]
                    && g <= gaps[k + 1]
                    && k.abs_diff(j) > sep
                    && g < second.0
                {
                    second = (g, k as f64);
                }
            }
        }
        SideContact {
            gap_m: gap,
            u,
            second_gap_m: second.0 - gap,
            second_u: second.1,
        }
    }
}

/// Detailed contact result at one lateral displacement (a row of the table).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactRow {
    pub y_m: f64,
    pub geometry: WheelsetGeometry,
    /// Contact point on the rail profile (rail-profile coordinates), m: left, right.
    pub rail_contact_y_m: [f64; 2],
    /// Contact point on the wheel profile (wheel-profile coordinates, not the file's), m.
    pub wheel_contact_y_m: [f64; 2],
    /// Gap at the secondary contact candidate (∞ if none), m; ≈ 0 means two-point contact.
    pub second_gap_m: [f64; 2],
    /// Secondary contact candidate on the wheel profile (profile coordinates), m.
    pub second_wheel_y_m: [f64; 2],
}

const NF: usize = 14;

/// Contact geometry lookup table (implements [`ContactGeometry`] by linear interpolation on
/// a uniform grid of lateral displacement; values beyond the range are held at the ends).
#[derive(Debug, Clone)]
pub struct ContactTable {
    pub params: WheelsetParams,
    y0_m: f64,
    dy_m: f64,
    core: Vec<[f64; NF]>,
    rows: Vec<ContactRow>,
    /// The wheel profiles (left, right) and rail profiles (left, right) as used.
    pub profiles: [Profile; 4],
}

impl ContactTable {
    /// Table for a wheelset with the same wheel profile on both wheels and the same rail on
    /// both sides (the right side is the mirror image of the left).
    pub fn build(
        wheel: &Profile,
        rail: &Profile,
        params: &WheelsetParams,
    ) -> Result<Self, ContactError> {
        Self::build_pair([wheel, wheel], [rail, rail], params)
    }

    /// Table for possibly different left/right wheel and rail profiles, each in its own
    /// profile coordinates (y toward its field side).
    pub fn build_pair(
        wheels: [&Profile; 2],
        rails: [&Profile; 2],
        params: &WheelsetParams,
    ) -> Result<Self, ContactError> {
        params.validate("wheelset")?;
        let p = *params;
        let mk = |w: &Profile, r: &Profile| -> Result<Side, ContactError> {
            let wheel = Grid::from_profile(w, p.profile_step_m, 0.0)?;
            let mut rail = Grid::from_profile(r, p.profile_step_m, p.rail_rotation_rad)?;
            // reference the rail to its highest point
            let (itop, ztop) = rail
                .z
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |a, (i, &z)| if z < a.1 { (i, z) } else { a },
                );
            for z in &mut rail.z {
                *z -= ztop;
            }
            // gauge point: first point on the gauge side of the top deeper than the depth
            let mut yg = None;
            for i in (0..itop).rev() {
                if rail.z[i] >= p.gauge_measuring_depth_m {
                    let (za, zb) = (rail.z[i], rail.z[i + 1]);
                    let f = (p.gauge_measuring_depth_m - zb) / (za - zb);
                    yg = Some(rail.y0 + (i as f64 + 1.0 - f) * rail.h);
                    break;
                }
            }
            let yg = yg.ok_or_else(|| {
                ContactError::Geometry(format!(
                    "rail {} never reaches the gauge measuring depth on its gauge side",
                    r.name
                ))
            })?;
            if w.kind != super::profile::ProfileKind::Wheel
                || r.kind != super::profile::ProfileKind::Rail
            {
                return Err(ContactError::Geometry(format!(
                    "expected a wheel and a rail profile, got {} ({:?}) and {} ({:?})",
                    w.name, w.kind, r.name, r.kind
                )));
            }
            Ok(Side {
                wheel,
                rail,
                wheel_offset_m: 0.5 * p.flange_back_m - p.wheel_inner_face_y_m,
                rail_offset_m: 0.5 * p.track_gauge_m - yg,
                wheel_profile: w.clone(),
            })
        };
        let sides = [mk(wheels[0], rails[0])?, mk(wheels[1], rails[1])?];
        let r0 = p.nominal_radius_m;
        let e_star = p.young_modulus_pa / (2.0 * (1.0 - p.poisson_ratio * p.poisson_ratio));
        let n = (2.0 * p.y_range_m / p.y_step_m).round() as usize + 1;
        let y0 = -p.y_range_m;
        let dy = 2.0 * p.y_range_m / (n - 1) as f64;
        let mut rows = Vec::with_capacity(n);
        let solve = |y: f64| -> Result<(f64, SideContact, SideContact), ContactError> {
            let f = |phi: f64| {
                let (sn, cs) = phi.sin_cos();
                sides[0].gap(y, sn, cs, 1.0, r0, false).gap_m
                    - sides[1].gap(y, sn, cs, -1.0, r0, false).gap_m
            };
            let (mut a, mut b) = (-0.05, 0.05);
            let (mut fa, mut fb) = (f(a), f(b));
            if !(fa.is_finite() && fb.is_finite()) || fa * fb > 0.0 {
                return Err(ContactError::Geometry(format!(
                    "no contact solution at y = {:.2} mm (wheel off the rail?)",
                    y * 1e3
                )));
            }
            let mut side = 0i32;
            for _ in 0..100 {
                // Illinois regula falsi
                let c = (a * fb - b * fa) / (fb - fa);
                let fc = f(c);
                if fc * fb > 0.0 {
                    b = c;
                    fb = fc;
                    if side == -1 {
                        fa *= 0.5;
                    }
                    side = -1;
                } else {
                    a = c;
                    fa = fc;
                    if side == 1 {
                        fb *= 0.5;
                    }
                    side = 1;
                }
                if (b - a).abs() < 1e-12 || fc.abs() < 1e-13 {
                    break;
                }
            }
            let phi = if fa.abs() < fb.abs() { a } else { b };
            let (sn, cs) = phi.sin_cos();
            Ok((
                phi,
                sides[0].gap(y, sn, cs, 1.0, r0, true),
                sides[1].gap(y, sn, cs, -1.0, r0, true),
            ))
        };
        for i in 0..n {
            let y = y0 + i as f64 * dy;
            let (phi, cl, cr) = solve(y)?;
            let rise = -(cl.gap_m + cr.gap_m) * 0.5;
            let mut wc = [WheelContact::default(); 2];
            let mut rail_y = [0.0; 2];
            let mut wheel_y = [0.0; 2];
            let mut second_gap = [0.0; 2];
            let mut second_y = [0.0; 2];
            for (k, (side, c)) in sides.iter().zip([cl, cr]).enumerate() {
                let sign = if k == 0 { 1.0 } else { -1.0 };
                let w = &side.wheel;
                let yw = w.y0 + c.u * w.h;
                let (zw, dzw, kw) = w.at(yw).unwrap_or((w.z[0], w.dz[0], w.k[0]));
                let radius = r0 + zw;
                let gamma = (-dzw).atan() + sign * phi;
                let l = side.wheel_offset_m + yw;
                let (sn, cs) = phi.sin_cos();
                let p_track = sign * cs * l + sn * (r0 + zw) + y;
                let yr = sign * p_track - side.rail_offset_m;
                let kr = side.rail.at(yr).map(|v| v.2).unwrap_or(0.0);
                let curv_a = gamma.cos() / (2.0 * radius);
                let curv_b = (0.5 * (kr - kw)).clamp(curv_a / 50.0, curv_a * 50.0);
                let (ha, hb) = super::hertz::hertz_semi_axes(curv_a, curv_b, e_star, 1.0)
                    .unwrap_or((0.0, 0.0));
                let tr = side.wheel_profile.file_transform;
                let (yfile, _) = tr.to_file(yw, zw);
                wc[k] = WheelContact {
                    rolling_radius_m: radius,
                    contact_angle_rad: gamma,
                    contact_y_m: p_track,
                    contact_y_on_wheel_m: yfile / tr.units_len_per_m,
                    hertz_a_per_n13_m: ha,
                    hertz_b_per_n13_m: hb,
                };
                rail_y[k] = yr;
                wheel_y[k] = yw;
                second_gap[k] = c.second_gap_m;
                second_y[k] = w.y0 + c.second_u * w.h;
            }
            rows.push(ContactRow {
                y_m: y,
                geometry: WheelsetGeometry {
                    left: wc[0],
                    right: wc[1],
                    roll_rad: phi,
                    centre_rise_m: rise,
                },
                rail_contact_y_m: rail_y,
                wheel_contact_y_m: wheel_y,
                second_gap_m: second_gap,
                second_wheel_y_m: second_y,
            });
        }
        // centre rise relative to the centred wheelset (y = 0 row, or nearest)
        let (_, cl0, cr0) = solve(0.0)?;
        let rise_centre = -(cl0.gap_m + cr0.gap_m) * 0.5;
        for r in &mut rows {
            r.geometry.centre_rise_m -= rise_centre;
        }
        let core = rows.iter().map(|r| pack(&r.geometry)).collect();
        let profiles = [
            wheels[0].clone(),
            wheels[1].clone(),
            rails[0].clone(),
            rails[1].clone(),
        ];
        Ok(Self {
            params: p,
            y0_m: y0,
            dy_m: dy,
            core,
            rows,
            profiles,
        })
    }

    /// The computed rows, in increasing y.
    pub fn rows(&self) -> &[ContactRow] {
        &self.rows
    }

    /// The rolling-radius difference Δr(y) of the table, for [`super::conicity`].
    pub fn delta_r(&self) -> super::conicity::DeltaR {
        super::conicity::DeltaR {
            y_m: self.rows.iter().map(|r| r.y_m).collect(),
            delta_r_m: self.rows.iter().map(|r| r.geometry.delta_r_m()).collect(),
        }
    }

    /// Lateral force of the normal forces on the wheelset per unit axle load at displacement
    /// `y` (−(tan γ_L − tan γ_R)/2, the axle load shared equally and creep forces ignored).
    pub fn lateral_force_per_load(&self, y_m: f64) -> f64 {
        let g = self.eval(y_m);
        -0.5 * (g.left.contact_angle_rad.tan() - g.right.contact_angle_rad.tan())
    }

    /// Gravitational stiffness per unit axle load, 1/m: −d(lateral force per load)/dy, by
    /// central differences over two table steps.
    pub fn gravitational_stiffness_per_load_1_per_m(&self, y_m: f64) -> f64 {
        let h = 2.0 * self.dy_m;
        -(self.lateral_force_per_load(y_m + h) - self.lateral_force_per_load(y_m - h)) / (2.0 * h)
    }

    /// Range of lateral displacement covered, m.
    pub fn y_range_m(&self) -> (f64, f64) {
        (
            self.y0_m,
            self.y0_m + (self.core.len() - 1) as f64 * self.dy_m,
        )
    }
}

fn pack(g: &WheelsetGeometry) -> [f64; NF] {
    [
        g.left.rolling_radius_m,
        g.left.contact_angle_rad,
        g.left.contact_y_m,
        g.left.contact_y_on_wheel_m,
        g.left.hertz_a_per_n13_m,
        g.left.hertz_b_per_n13_m,
        g.right.rolling_radius_m,
        g.right.contact_angle_rad,
        g.right.contact_y_m,
        g.right.contact_y_on_wheel_m,
        g.right.hertz_a_per_n13_m,
        g.right.hertz_b_per_n13_m,
        g.roll_rad,
        g.centre_rise_m,
    ]
}

impl ContactGeometry for ContactTable {
    #[inline]
    fn eval(&self, y_m: f64) -> WheelsetGeometry {
        let n = self.core.len();
        let u = ((y_m - self.y0_m) / self.dy_m).clamp(0.0, (n - 1) as f64);
        let u = if u.is_nan() { ((n - 1) / 2) as f64 } else { u };
        let i = (u as usize).min(n - 2);
        let f = u - i as f64;
        let (a, b) = (&self.core[i], &self.core[i + 1]);
        let v: [f64; NF] = std::array::from_fn(|k| a[k] + f * (b[k] - a[k]));
        let w = |o: usize| WheelContact {
            rolling_radius_m: v[o],
            contact_angle_rad: v[o + 1],
            contact_y_m: v[o + 2],
            contact_y_on_wheel_m: v[o + 3],
            hertz_a_per_n13_m: v[o + 4],
            hertz_b_per_n13_m: v[o + 5],
        };
        WheelsetGeometry {
            left: w(0),
            right: w(6),
            roll_rad: v[12],
            centre_rise_m: v[13],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wheelrail::profile::ProfileKind;

    /// Wheel profile of a pure cone of conicity `lambda` (radius increase toward the flange,
    /// i.e. toward −y), over y ∈ [−60, 60] mm.
    fn cone(lambda: f64) -> Profile {
        let pts: Vec<(f64, f64)> = (-600..=600)
            .map(|i| i as f64 * 1e-4)
            .map(|y| (y, -lambda * y))
            .collect();
        Profile::from_points("cone", ProfileKind::Wheel, &pts).unwrap()
    }

    /// Circular rail head of radius `r` (top at y = 0), down to 20 mm depth.
    fn circle_rail(r: f64) -> Profile {
        let pts: Vec<(f64, f64)> = (-400..=400)
            .map(|i| i as f64 * 1e-4)
            .filter(|y: &f64| y.abs() < r)
            .map(|y| (y, r - (r * r - y * y).sqrt()))
            .filter(|p| p.1 < 0.02)
            .collect();
        Profile::from_points("circle", ProfileKind::Rail, &pts).unwrap()
    }

    fn params() -> WheelsetParams {
        WheelsetParams {
            gauge_measuring_depth_m: 0.010,
            nominal_radius_m: 0.46,
            y_range_m: 0.006,
            y_step_m: 1e-4,
            ..WheelsetParams::default()
        }
    }

    /// Closed form: a pure cone on a knife-edge rail. Without roll Δr = 2 λ y (the textbook
    /// linearisation, [`super::super::geometry::ConeContact`]); the rigid wheelset also rolls
    /// by φ, which shifts the wheel treads by r0·φ over the rails, so the exact rigid result is
    /// Δr = 2 λ (y + r0 φ) ≈ 2 λ y (1 + λ r0 / b0) (3 % at λ = 0.05, r0 = 0.46 m). Checked here
    /// with a 10 mm rail head radius standing in for the knife edge (its own error 2 λ R φ is
    /// 0.07 %), the contact angle is atan λ plus/minus the roll, and the EN 15302 conicity of the
    /// table is λ / (1 − λ r0 / b0); the gravitational stiffness is Wickens' closed form.
    #[test]
    fn cone_gives_linear_delta_r() {
        let p = WheelsetParams {
            gauge_measuring_depth_m: 0.005,
            ..params()
        };
        let lambda = 0.05;
        let t = ContactTable::build(&cone(lambda), &circle_rail(0.01), &p).unwrap();
        for y in [-0.005, -0.002, 0.001, 0.004] {
            let g = t.eval(y);
            let exact = 2.0 * lambda * (y + p.nominal_radius_m * g.roll_rad);
            assert!(
                (g.delta_r_m() - exact).abs() < 2e-3 * exact.abs() + 2e-7,
                "y {y}: Δr {} vs {exact}",
                g.delta_r_m()
            );
            let lin = 2.0 * lambda * y * (1.0 + lambda * p.nominal_radius_m / 0.7465);
            assert!(
                (g.delta_r_m() - lin).abs() < 3e-3 * lin.abs() + 2e-7,
                "y {y}: Δr {} vs {lin}",
                g.delta_r_m()
            );
            assert!((g.left.contact_angle_rad - g.roll_rad - lambda.atan()).abs() < 1e-6);
            assert!((g.right.contact_angle_rad + g.roll_rad - lambda.atan()).abs() < 1e-6);
        }
        let ce = crate::wheelrail::conicity::equivalent_conicity(&t.delta_r(), 0.003).unwrap();
        let expected = lambda / (1.0 - lambda * p.nominal_radius_m / 0.7465);
        assert!(
            (ce - expected).abs() < 3e-3 * expected,
            "{ce} vs {expected}"
        );
        // gravitational stiffness per unit axle load (Wickens: roll φ = λ y / (b0 − λ r0),
        // lateral force −W φ / cos² γ): λ / ((b0 − λ r0) cos² γ), with b0 the half distance of
        // the contact points, here 717.5 + 8.66 − 0.50 mm on the 10 mm rail head
        let b0 = t.eval(0.0).left.contact_y_m;
        let kg = lambda / ((b0 - lambda * p.nominal_radius_m) * lambda.atan().cos().powi(2));
        for y in [-0.003, 0.002] {
            let k = t.gravitational_stiffness_per_load_1_per_m(y);
            assert!((k - kg).abs() < 0.02 * kg, "y {y}: k_g/W {k} vs {kg}");
        }
    }

    /// Closed form for two circular profiles: a wheel tread of (convex) radius Rw on a rail head
    /// of radius Rr, both tangent to the 1:∞ plane at y = 0: the contact angle is
    /// γ(y) = asin(y / (Rw + Rr)) for the left wheel (exact for rigid circles without roll;
    /// the roll here is a few µrad and is added), and the contact point moves on the wheel by
    /// −y·Rw/(Rw + Rr); the Hertz semi-axes follow from the two radii and the wheel radius.
    #[test]
    fn two_circles_give_known_contact_angle() {
        let rw = 0.10;
        let rr = 0.30;
        let pts: Vec<(f64, f64)> = (-600..=600)
            .map(|i| i as f64 * 1e-4)
            .map(|y| (y, -(rw - (rw * rw - y * y).sqrt())))
            .collect();
        let wheel = Profile::from_points("circle wheel", ProfileKind::Wheel, &pts).unwrap();
        // gauge depth chosen so that the rail crest lies under the wheel crest at y = 0:
        // rail offset 0.7175 + 0.029 = wheel offset 0.6765 + 0.070
        let depth = rr - (rr * rr - 0.029f64.powi(2)).sqrt();
        let t = ContactTable::build(
            &wheel,
            &circle_rail(rr),
            &WheelsetParams {
                gauge_measuring_depth_m: depth,
                ..params()
            },
        )
        .unwrap();
        for y in [-0.005, -0.0025, 0.0025, 0.005] {
            let row = t
                .rows()
                .iter()
                .min_by(|a, b| (a.y_m - y).abs().total_cmp(&(b.y_m - y).abs()))
                .unwrap();
            let g = row.geometry;
            // left wheel: displacement y to the left moves the wheel's contact toward its field side
            let expected = (-row.y_m / (rw + rr)).asin() + g.roll_rad;
            assert!(
                (g.left.contact_angle_rad - expected).abs() < 2e-4,
                "y {y}: γ {} vs {expected}",
                g.left.contact_angle_rad
            );
            assert!((row.wheel_contact_y_m[0] + row.y_m * rw / (rw + rr)).abs() < 5e-5);
            // Hertz semi-axes from the closed-form relative curvatures: A = cos γ / (2 r)
            // (rolling direction), B = (1/Rw + 1/Rr)/2 (lateral), E* = E / (2 (1 − ν²))
            let p = WheelsetParams::default();
            let e_star = p.young_modulus_pa / (2.0 * (1.0 - p.poisson_ratio.powi(2)));
            let a_curv = g.left.contact_angle_rad.cos() / (2.0 * g.left.rolling_radius_m);
            let (ha, hb) = crate::wheelrail::hertz::hertz_semi_axes(
                a_curv,
                0.5 * (1.0 / rw + 1.0 / rr),
                e_star,
                1.0,
            )
            .unwrap();
            assert!(
                (g.left.hertz_a_per_n13_m - ha).abs() < 2e-3 * ha,
                "a {} vs {ha}",
                g.left.hertz_a_per_n13_m
            );
            assert!(
                (g.left.hertz_b_per_n13_m - hb).abs() < 5e-3 * hb,
                "b {} vs {hb}",
                g.left.hertz_b_per_n13_m
            );
        }
    }

    /// Bad parameters are errors naming the field; the lookup clamps beyond its range and
    /// does not panic on NaN; a wheel passed as the rail is refused.
    #[test]
    fn validation_and_robust_lookup() {
        let bad = WheelsetParams {
            flange_back_m: f64::NAN,
            ..WheelsetParams::default()
        };
        let e = ContactTable::build(&cone(0.05), &circle_rail(0.3), &bad).unwrap_err();
        assert!(e.to_string().contains("wheelset.flange_back_m"), "{e}");
        assert!(ContactTable::build(&cone(0.05), &cone(0.05), &params()).is_err());
        let t = ContactTable::build(
            &cone(0.05),
            &circle_rail(0.3),
            &WheelsetParams {
                gauge_measuring_depth_m: 0.002,
                ..params()
            },
        )
        .unwrap();
        assert_eq!(t.eval(1.0), t.eval(t.y_range_m().1));
        assert!(t.eval(f64::NAN).left.rolling_radius_m.is_finite());
        let text = toml::to_string(&WheelsetParams::default()).unwrap();
        assert_eq!(
            toml::from_str::<WheelsetParams>(&text).unwrap(),
            WheelsetParams::default()
        );
        assert!(toml::from_str::<WheelsetParams>("gauge_m = 1.4").is_err());
    }

    /// Symmetric profiles give an antisymmetric Δr(y) and mirrored contact angles.
    #[test]
    fn symmetric_profiles_give_antisymmetric_delta_r() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
        let w = Profile::read_simpack(dir.join("MBench_S1002_v3.prw")).unwrap();
        let r = Profile::read_simpack(dir.join("MBench_UIC60_v3.prr")).unwrap();
        let t = ContactTable::build(
            &w,
            &r,
            &WheelsetParams {
                y_step_m: 1e-4,
                ..WheelsetParams::default()
            },
        )
        .unwrap();
        let rows = t.rows();
        let n = rows.len();
        for i in 0..n {
            let (a, b) = (&rows[i], &rows[n - 1 - i]);
            assert!((a.y_m + b.y_m).abs() < 1e-12);
            assert!(
                (a.geometry.delta_r_m() + b.geometry.delta_r_m()).abs() < 2e-6,
                "y {}",
                a.y_m
            );
            assert!(
                (a.geometry.left.contact_angle_rad - b.geometry.right.contact_angle_rad).abs()
                    < 1e-4
            );
            assert!((a.geometry.roll_rad + b.geometry.roll_rad).abs() < 1e-6);
        }
        // flange contact appears at large displacement: the largest contact angle approaches
        // the S1002 flange angle (70° = 1.22 rad)
        let gmax = rows
            .iter()
            .map(|r| r.geometry.left.contact_angle_rad)
            .fold(0.0, f64::max);
        assert!(gmax > 1.1 && gmax < 1.23, "{gmax}");
        // Hertz semi-axes are finite and positive everywhere, a few mm at 100 kN
        let g = t.eval(0.0);
        let a = g.left.hertz_a_per_n13_m * 1e5f64.cbrt();
        assert!(a > 2e-3 && a < 1e-2, "a = {a}");
        // gravitational stiffness is positive (restoring) around the centre
        assert!(t.gravitational_stiffness_per_load_1_per_m(0.002) > 0.0);
    }
}
