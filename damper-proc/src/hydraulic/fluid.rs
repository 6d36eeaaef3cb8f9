//! Oil properties: the equation of state with entrained air and the orifice law with a smooth
//! laminar–turbulent transition, as hydraulic 1-D tools model them.

use super::thermal::{OilTemperatureLaw, walther_constants, walther_viscosity_mm2_per_s};
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Properties of the damper oil (the reference damper's) and of the air entrained in it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct OilParams {
    /// Liquid density at the reference pressure, kg/m³ (reference damper: 830).
    pub density_kg_per_m3: f64,
    /// Dynamic viscosity, Pa·s (reference damper: 0.0392).
    pub viscosity_pa_s: f64,
    /// Bulk modulus of the air-free liquid, Pa (reference damper: 17 000 bar).
    pub bulk_modulus_pa: f64,
    /// Entrained air, volume fraction at the reference pressure (reference damper: 1 ‰).
    pub air_fraction: f64,
    /// Reference pressure of the air fraction and the density, Pa absolute (assumed atmospheric,
    /// 101 325 Pa: the reference study's damper data give the fraction "at atmospheric pressure").
    pub reference_pressure_pa: f64,
    /// Polytropic index of the entrained air (≈ 1.4, an estimate to start from, not a measured
    /// value).
    pub polytropic_index: f64,
    /// Cavitation floor, Pa absolute. Assumed 2 kPa, the order of the vapour pressure of a
    /// mineral damper oil with its dissolved gas; below it the chamber holds a vapour cavity at
    /// this pressure.
    pub vapour_pressure_pa: f64,
    /// Temperature dependence: the density, viscosity and bulk modulus above hold at its
    /// reference temperature (see [`OilTemperatureLaw`]).
    pub temperature: OilTemperatureLaw,
}

impl Default for OilParams {
    fn default() -> Self {
        Self {
            density_kg_per_m3: 830.0,
            viscosity_pa_s: 0.0392,
            bulk_modulus_pa: 1.7e9,
            air_fraction: 1e-3,
            reference_pressure_pa: 101_325.0,
            polytropic_index: 1.4,
            vapour_pressure_pa: 2e3,
            temperature: OilTemperatureLaw::default(),
        }
    }
}

impl Validate for OilParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(
            path,
            "density_kg_per_m3",
            self.density_kg_per_m3,
            500.0,
            1500.0,
        )?;
        // > 0, and at most 10 Pa·s: an ISO VG 46 oil near −30 °C (≈ 5–10 Pa·s); above it the
        // value is a unit slip (mPa·s given as Pa·s), not an oil.
        validate::positive(path, "viscosity_pa_s", self.viscosity_pa_s)?;
        validate::in_range(path, "viscosity_pa_s", self.viscosity_pa_s, 0.0, 10.0)?;
        validate::in_range(path, "bulk_modulus_pa", self.bulk_modulus_pa, 1e8, 1e10)?;
        validate::in_range(path, "air_fraction", self.air_fraction, 0.0, 0.1)?;
        validate::in_range(
            path,
            "reference_pressure_pa",
            self.reference_pressure_pa,
            1e4,
            1e7,
        )?;
        validate::in_range(path, "polytropic_index", self.polytropic_index, 1.0, 1.67)?;
        validate::in_range(
            path,
            "vapour_pressure_pa",
            self.vapour_pressure_pa,
            1.0,
            0.5 * self.reference_pressure_pa,
        )?;
        self.temperature
            .validate(&validate::join(path, "temperature"))?;
        let nu_ref = self.kinematic_viscosity_m2_per_s() * 1e6;
        if nu_ref.is_nan() || nu_ref <= self.temperature.second_point_viscosity_mm2_per_s {
            return Err(ConfigError::new(
                validate::join(path, "temperature.second_point_viscosity_mm2_per_s"),
                self.temperature.second_point_viscosity_mm2_per_s,
                "must be below the viscosity at the reference temperature (viscosity_pa_s / density_kg_per_m3)",
            ));
        }
        Ok(())
    }
}

impl OilParams {
    /// The properties at temperature `t_c`, °C (ASTM D341 viscosity through the reference
    /// point `(T_ref, μ/ρ)` and the law's second point; density and bulk modulus by their
    /// coefficients). Equal to `self` at the reference temperature.
    pub fn at_temperature(&self, t_c: f64) -> OilParams {
        let law = &self.temperature;
        let dt = t_c - law.reference_temperature_c;
        let nu_ref = self.kinematic_viscosity_m2_per_s() * 1e6;
        let (a, b) = walther_constants(
            law.reference_temperature_c,
            nu_ref,
            law.second_point_temperature_c,
            law.second_point_viscosity_mm2_per_s,
        );
        let nu = if dt == 0.0 {
            nu_ref
        } else {
            walther_viscosity_mm2_per_s(a, b, t_c)
        } * 1e-6;
        let rho = self.density_kg_per_m3 * (1.0 - law.expansion_per_k * dt);
        OilParams {
            density_kg_per_m3: rho,
            viscosity_pa_s: nu * rho,
            bulk_modulus_pa: self.bulk_modulus_pa
                * (-law.bulk_modulus_coefficient_per_k * dt).exp(),
            ..*self
        }
    }

    /// Kinematic viscosity ν = μ/ρ, m²/s.
    pub fn kinematic_viscosity_m2_per_s(&self) -> f64 {
        self.viscosity_pa_s / self.density_kg_per_m3
    }

    /// Specific volume of the mixture per unit liquid mass at absolute pressure `p`, m³/kg, and
    /// its derivative dv/dp. Liquid: `v_l = exp(−(p − p0)/β_l)/ρ0`; air (moving with the oil):
    /// `v_a = x0/(1 − x0)/ρ0 · (p0/p)^(1/n)`. Below the cavitation floor `p_v` the chamber
    /// opens a vapour cavity: `v` continues linearly with a slope 1000 × steeper than at `p_v`,
    /// so the pressure stays pinned just below `p_v` whatever the volume.
    #[inline]
    pub fn specific_volume(&self, p: f64) -> (f64, f64) {
        let pv = self.vapour_pressure_pa;
        if p >= pv {
            self.specific_volume_mixture(p)
        } else {
            let (v, dv) = self.specific_volume_mixture(pv);
            let s = 1000.0 * dv; // dv < 0
            (v + s * (p - pv), s)
        }
    }

    #[inline]
    fn specific_volume_mixture(&self, p: f64) -> (f64, f64) {
        let rho0 = self.density_kg_per_m3;
        let vl = (-(p - self.reference_pressure_pa) / self.bulk_modulus_pa).exp() / rho0;
        let dvl = -vl / self.bulk_modulus_pa;
        if self.air_fraction <= 0.0 {
            return (vl, dvl);
        }
        let n = self.polytropic_index;
        let va0 = self.air_fraction / (1.0 - self.air_fraction) / rho0;
        let va = va0 * (self.reference_pressure_pa / p).powf(1.0 / n);
        let dva = -va / (n * p);
        (vl + va, dvl + dva)
    }

    /// Effective bulk modulus of the mixture at absolute pressure `p`, `β_e = −v / (dv/dp)`, Pa.
    /// Equals the common form `1/β_e = x/(n p) + (1 − x)/β_l` with `x` the air volume
    /// fraction at `p` (to first order in the liquid compressibility).
    pub fn effective_bulk_modulus_pa(&self, p: f64) -> f64 {
        let (v, dv) = self.specific_volume(p);
        -v / dv
    }
}

/// The orifice law of 1-D hydraulic tools:
/// `Q = Cq · A · u · sign(Δp)`, `u = √(2|Δp|/ρ)`, `Cq = Cq_max · tanh(2λ/λ_crit)`,
/// flow number `λ = d_h u / ν`. Laminar for `λ ≪ λ_crit` (`Q ∝ Δp`), turbulent for
/// `λ ≫ λ_crit` (`Q ∝ √Δp`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct OrificeLaw {
    /// Turbulent discharge coefficient (0.7, a sharp-edged orifice: an estimate to start from, not
    /// a measured value).
    pub cq_max: f64,
    /// Critical flow number (1000: an estimate to start from, not a measured value).
    pub critical_flow_number: f64,
}

impl Default for OrificeLaw {
    fn default() -> Self {
        Self {
            cq_max: 0.7,
            critical_flow_number: 1000.0,
        }
    }
}

impl Validate for OrificeLaw {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(path, "cq_max", self.cq_max, 0.05, 1.0)?;
        validate::in_range(
            path,
            "critical_flow_number",
            self.critical_flow_number,
            1.0,
            1e5,
        )
    }
}

/// Discharge law of a short cylindrical orifice of length `L` and bore `d` (2 ≤ L/d ≤ 10), the
/// correlation of Lichtarowicz, Duggins & Markland (J. Mech. Eng. Sci. 7(2), 1965, 210–219,
/// "Discharge coefficients for incompressible non-cavitating flow through long orifices"):
/// `1/Cd = 1/Cd_u + 20 (1 + 2.25 L/d) / Re`, with the ultimate (turbulent) coefficient
/// `Cd_u = 0.827 − 0.0085 L/d` and `Re = d √(2Δp/ρ) / ν` (ideal jet velocity). Laminar at
/// small Re (`Q ∝ Δp`, the entry and developing-flow losses of the bore), turbulent
/// `Q = Cd_u A √(2Δp/ρ)` at large Re, smooth in between; the length enters both.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ShortOrificeLaw {
    /// Bore length L, m. Not disclosed: assumed 1 mm, the wall of the auxiliary piston the
    /// orifice is drilled through (L/d = 5 for the 0.2 mm orifice).
    pub length_m: f64,
}

impl Default for ShortOrificeLaw {
    fn default() -> Self {
        Self { length_m: 1e-3 }
    }
}

impl Validate for ShortOrificeLaw {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(path, "length_m", self.length_m, 1e-5, 0.05)
    }
}

impl ShortOrificeLaw {
    /// `Cd_u` for bore `d`: `0.827 − 0.0085 L/d`, with L/d clamped to the correlation's range
    /// 2…10 (below 2 the jet does not reattach; taken at its L/d = 2 value).
    pub fn ultimate_cd(&self, d_m: f64) -> f64 {
        0.827 - 0.0085 * (self.length_m / d_m).clamp(2.0, 10.0)
    }

    /// Discharge coefficient at `dp` for bore `d` (the closed form above).
    pub fn discharge_coefficient(&self, oil: &OilParams, d_m: f64, dp_pa: f64) -> f64 {
        let re = d_m * (2.0 * dp_pa.abs() / oil.density_kg_per_m3).sqrt()
            / oil.kinematic_viscosity_m2_per_s();
        1.0 / (1.0 / self.ultimate_cd(d_m) + 20.0 * (1.0 + 2.25 * self.length_m / d_m) / re)
    }
}

/// Precomputed constants of one short orifice: `Q/A = u²/(a u + b)`, `u = √(2|Δp|/ρ)`,
/// `a = 1/Cd_u`, `b = 20 (1 + 2.25 L/d) ν/d`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ShortOrifice {
    a: f64,
    b: f64,
    two_over_rho: f64,
}

impl ShortOrifice {
    pub(crate) fn new(law: &ShortOrificeLaw, oil: &OilParams, d_m: f64) -> Self {
        Self::with_props(
            law,
            d_m,
            oil.kinematic_viscosity_m2_per_s(),
            oil.density_kg_per_m3,
        )
    }

    /// With the kinematic viscosity and density given (temperature-dependent oil).
    pub(crate) fn with_props(law: &ShortOrificeLaw, d_m: f64, nu: f64, rho: f64) -> Self {
        Self {
            a: 1.0 / law.ultimate_cd(d_m),
            b: 20.0 * (1.0 + 2.25 * law.length_m / d_m) * nu / d_m,
            two_over_rho: 2.0 / rho,
        }
    }

    /// Flow per unit area and d/dΔp. Antisymmetric, smooth through 0 (slope `2/(ρ b)`).
    #[inline]
    pub(crate) fn unit_flow(&self, dp: f64) -> (f64, f64) {
        let u = (self.two_over_rho * dp.abs()).sqrt();
        let den = self.a * u + self.b;
        let q = u * u / den;
        let dq = 0.5 * self.two_over_rho * (self.a * u + 2.0 * self.b) / (den * den);
        (q.copysign(dp), dq)
    }
}

/// Precomputed constants of one orifice with fixed hydraulic diameter.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Orifice {
    /// `Cq_max`.
    cq_max: f64,
    /// `2 d_h / (ν λ_crit)`: `Cq = Cq_max tanh(k u)`, s/m.
    k_per_u: f64,
    /// `2/ρ`.
    two_over_rho: f64,
}

impl Orifice {
    pub(crate) fn new(law: &OrificeLaw, oil: &OilParams, hydraulic_diameter_m: f64) -> Self {
        Self::with_props(
            law,
            hydraulic_diameter_m,
            oil.kinematic_viscosity_m2_per_s(),
            oil.density_kg_per_m3,
        )
    }

    /// With the kinematic viscosity and density given (temperature-dependent oil).
    pub(crate) fn with_props(
        law: &OrificeLaw,
        hydraulic_diameter_m: f64,
        nu: f64,
        rho: f64,
    ) -> Self {
        Self {
            cq_max: law.cq_max,
            k_per_u: 2.0 * hydraulic_diameter_m / (nu * law.critical_flow_number),
            two_over_rho: 2.0 / rho,
        }
    }

    /// Flow per unit area and its derivative with respect to Δp: `(Q/A, d(Q/A)/dΔp)`.
    /// Antisymmetric in Δp, smooth through 0 (the laminar branch is linear).
    #[inline]
    pub(crate) fn unit_flow(&self, dp: f64) -> (f64, f64) {
        let a = dp.abs();
        let u = (self.two_over_rho * a).sqrt();
        let ku = self.k_per_u * u;
        if ku < 1e-6 {
            // tanh(ku) ≈ ku: Q/A = Cq_max k u² = Cq_max k (2/ρ) Δp.
            let g = self.cq_max * self.k_per_u * self.two_over_rho;
            return (g * dp, g);
        }
        let t = fast_tanh(ku);
        let q = self.cq_max * t * u;
        // dQ/du = Cq_max (tanh + ku sech²); du/d|Δp| = (1/ρ)/u = two_over_rho / (2u)
        let dq_du = self.cq_max * (t + ku * (1.0 - t * t));
        let dq_ddp = dq_du * self.two_over_rho / (2.0 * u);
        (q.copysign(dp), dq_ddp)
    }
}

/// `tanh(x)` for `x ≥ 0` from one `exp` (cheaper than libm's `tanh`), relative error
/// < 1e-14; below 0.01 the odd Taylor series to x⁷ (truncation < 1e-17 relative).
#[inline]
pub(crate) fn fast_tanh(x: f64) -> f64 {
    if x < 0.01 {
        let x2 = x * x;
        return x * (1.0 - x2 * (1.0 / 3.0 - x2 * (2.0 / 15.0 - x2 * 17.0 / 315.0)));
    }
    let e = (-2.0 * x).exp();
    (1.0 - e) / (1.0 + e)
}

/// Flow through an orifice of `area_m2` and hydraulic diameter `d_h` at `dp`, m³/s (positive
/// in the direction of the pressure drop).
pub fn orifice_flow(
    law: &OrificeLaw,
    oil: &OilParams,
    area_m2: f64,
    hydraulic_diameter_m: f64,
    dp_pa: f64,
) -> f64 {
    area_m2
        * Orifice::new(law, oil, hydraulic_diameter_m)
            .unit_flow(dp_pa)
            .0
}

/// The law's discharge coefficient at `dp` for hydraulic diameter `d_h`.
pub fn discharge_coefficient(
    law: &OrificeLaw,
    oil: &OilParams,
    hydraulic_diameter_m: f64,
    dp_pa: f64,
) -> f64 {
    let u = (2.0 * dp_pa.abs() / oil.density_kg_per_m3).sqrt();
    let lambda = hydraulic_diameter_m * u / oil.kinematic_viscosity_m2_per_s();
    law.cq_max * (2.0 * lambda / law.critical_flow_number).tanh()
}

/// Area of a circle of diameter `d`, m².
pub fn circle_area(d_m: f64) -> f64 {
    std::f64::consts::PI * 0.25 * d_m * d_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Closed form, laminar regime (λ ≪ λ_crit): tanh(x) → x gives
    /// `Q = 4 Cq_max d_h A Δp / (μ λ_crit)`, linear in Δp.
    #[test]
    fn orifice_law_laminar_limit_is_linear_in_pressure() {
        let oil = OilParams::default();
        let law = OrificeLaw::default();
        let d = 0.2e-3;
        let a = circle_area(d);
        for dp in [1.0, 10.0, 100.0] {
            let q = orifice_flow(&law, &oil, a, d, dp);
            let q_ref =
                4.0 * law.cq_max * d * a * dp / (oil.viscosity_pa_s * law.critical_flow_number);
            assert_relative_eq!(q, q_ref, max_relative = 1e-3);
            assert_relative_eq!(
                orifice_flow(&law, &oil, a, d, -dp),
                -q,
                max_relative = 1e-12
            );
        }
    }

    /// Closed form, turbulent regime (λ ≫ λ_crit): `Q = Cq_max A √(2Δp/ρ)`.
    #[test]
    fn orifice_law_turbulent_limit_is_square_root() {
        let oil = OilParams::default();
        let law = OrificeLaw::default();
        let d = 2e-3;
        let a = circle_area(d);
        let dp = 100e5; // λ ≈ 6600: tanh(13) = 1 − 1e-11
        let q = orifice_flow(&law, &oil, a, d, dp);
        assert_relative_eq!(q, 0.7 * a * (2.0 * dp / 830.0).sqrt(), max_relative = 1e-9);
    }

    /// The estimates to start from (not measured values): with ν ≈ 4.7e-5 m²/s the 0.45 mm orifice
    /// has Cq ≈ 0.2 at 1 bar and ≈ 0.7 at 160 bar; the 0.2 mm one ≈ 0.09 at 1 bar and ≈ 0.65 at
    /// 160 bar.
    #[test]
    fn discharge_coefficients_match_spec_examples() {
        let oil = OilParams::default();
        let law = OrificeLaw::default();
        assert_relative_eq!(
            discharge_coefficient(&law, &oil, 0.45e-3, 1e5),
            0.2,
            epsilon = 0.02
        );
        assert_relative_eq!(
            discharge_coefficient(&law, &oil, 0.45e-3, 160e5),
            0.7,
            epsilon = 0.02
        );
        assert_relative_eq!(
            discharge_coefficient(&law, &oil, 0.2e-3, 1e5),
            0.09,
            epsilon = 0.01
        );
        assert_relative_eq!(
            discharge_coefficient(&law, &oil, 0.2e-3, 160e5),
            0.65,
            epsilon = 0.03
        );
    }

    #[test]
    fn fast_tanh_matches_libm() {
        for i in 0..2000 {
            let x = 1e-6 + i as f64 * 0.01;
            assert!((fast_tanh(x) - x.tanh()).abs() <= 1e-14 * x.tanh(), "{x}");
        }
    }

    /// The analytic derivative agrees with a central difference in both regimes.
    #[test]
    fn orifice_derivative_matches_finite_difference() {
        let oil = OilParams::default();
        let o = Orifice::new(&OrificeLaw::default(), &oil, 0.45e-3);
        for dp in [-50e5_f64, -1e5, 300.0, 2e5, 60e5] {
            let h = 1e-4 * dp.abs();
            let fd = (o.unit_flow(dp + h).0 - o.unit_flow(dp - h).0) / (2.0 * h);
            assert_relative_eq!(o.unit_flow(dp).1, fd, max_relative = 1e-5);
        }
    }

    /// Closed forms of the short-orifice law: turbulent limit `Cd_u A √(2Δp/ρ)` with
    /// `Cd_u = 0.827 − 0.0085 L/d` (0.7845 at L/d = 5), laminar limit
    /// `Q = 2 A Δp d / (ρ ν 20 (1 + 2.25 L/d))`, the derivative against a central difference,
    /// and the Lichtarowicz coefficient at Re = 300 computed by hand: 1/(1/0.7845 + 20·12.25/300).
    #[test]
    fn short_orifice_law_limits_and_derivative() {
        let oil = OilParams::default();
        let law = ShortOrificeLaw::default();
        let d = 0.2e-3;
        let o = ShortOrifice::new(&law, &oil, d);
        let nu = oil.kinematic_viscosity_m2_per_s();
        assert_relative_eq!(law.ultimate_cd(d), 0.7845, max_relative = 1e-12);
        let dp = 1e11; // Re ≈ 6.6e4: the Re term is 0.3 % of 1/Cd_u
        assert_relative_eq!(
            o.unit_flow(dp).0,
            0.7845 * (2.0 * dp / 830.0).sqrt(),
            max_relative = 3e-3
        );
        let dp = 1e-8; // Re ≈ 2e-5
        assert_relative_eq!(
            o.unit_flow(dp).0,
            2.0 * dp * d / (830.0 * nu * 20.0 * 12.25),
            max_relative = 1e-3
        );
        for dp in [-30e5_f64, -2e3, 50.0, 1e5, 20e5] {
            let h = 1e-5 * dp.abs();
            let fd = (o.unit_flow(dp + h).0 - o.unit_flow(dp - h).0) / (2.0 * h);
            assert_relative_eq!(o.unit_flow(dp).1, fd, max_relative = 1e-5);
        }
        let u = 300.0 * nu / d;
        let dp = 0.5 * 830.0 * u * u;
        assert_relative_eq!(
            law.discharge_coefficient(&oil, d, dp),
            1.0 / (1.0 / 0.7845 + 20.0 * 12.25 / 300.0),
            max_relative = 1e-9
        );
        assert_relative_eq!(
            o.unit_flow(dp).0,
            law.discharge_coefficient(&oil, d, dp) * u,
            max_relative = 1e-9
        );
    }

    /// The estimated figures (not measured values) of the effective bulk modulus with 1 ‰ air:
    /// ≈ 0.13 GPa at 1 bar, ≈ 1 GPa at 5 bar, ≈ 1.7 GPa at 50 bar; and the closed form
    /// `1/β_e = x/(n p) + (1 − x)/β_l`.
    #[test]
    fn effective_bulk_modulus_matches_spec_form() {
        let oil = OilParams::default();
        assert_relative_eq!(
            oil.effective_bulk_modulus_pa(1e5),
            0.13e9,
            max_relative = 0.05
        );
        assert_relative_eq!(
            oil.effective_bulk_modulus_pa(5e5),
            1.0e9,
            max_relative = 0.06
        );
        assert_relative_eq!(
            oil.effective_bulk_modulus_pa(50e5),
            1.7e9,
            max_relative = 0.06
        );
        for p in [1e5, 3e5, 20e5, 100e5] {
            let x = {
                let va = 1e-3 * (oil.reference_pressure_pa / p).powf(1.0 / 1.4);
                let vl =
                    (1.0 - 1e-3) * (-(p - oil.reference_pressure_pa) / oil.bulk_modulus_pa).exp();
                va / (va + vl)
            };
            let inv = x / (1.4 * p) + (1.0 - x) / oil.bulk_modulus_pa;
            assert_relative_eq!(
                oil.effective_bulk_modulus_pa(p),
                1.0 / inv,
                max_relative = 1e-9
            );
        }
    }
}
