//! Temperature of the damper oil: the oil properties as functions of temperature
//! and a lumped thermal model of the damper.
//!
//! Oil. Kinematic viscosity by the Walther equation of ASTM D341,
//! `log10 log10(ν + 0.7) = A − B log10 T` (ν in mm²/s, T in K), through two points of the oil
//! ([`OilTemperatureLaw`]); density `ρ = ρ_ref (1 − α (T − T_ref))`; bulk modulus of the
//! air-free liquid `β = β_ref exp(−γ (T − T_ref))`; dynamic viscosity `μ = ν ρ`. At the reference
//! temperature (40 °C) every property equals the reference damper's value, so the damper calibrated
//! there is unchanged.
//!
//! Damper. One lumped temperature for oil, pressure tube and housing (their heat capacities
//! add), heated by the dissipated power `F ẋ` (all the work done on the damper over a cycle
//! ends as heat) and cooled by convection to ambient air, `h(v_air) A_s (T − T_amb)`, with `h`
//! the sum of a natural-convection coefficient and forced convection across a cylinder
//! (Hilpert's correlation `Nu = C Re^m Pr^{1/3}`, as tabulated in Incropera & DeWitt,
//! *Fundamentals of Heat and Mass Transfer*, Table 7.2), and by radiation to surroundings at the
//! ambient temperature, `ε σ A_s (T⁴ − T_amb⁴)` (kelvin). The air speed across the body is the
//! configured `air_speed_m_per_s` plus a fraction of the vehicle's speed, which the orchestrator
//! sets from the scenario ([`ThermalParams::vehicle_speed_m_per_s`]; 0 on the bench). Integrated
//! per coupling step by backward Euler with the radiation linearised at the step's start
//! temperature, `C (T₁ − T₀) = E_step − (h + h_r(T₀)) A_s dt (T₁ − T_amb)`, `h_r = ε σ (T₀² +
//! T_amb²)(T₀ + T_amb)`, so that the bookkeeping `stored = dissipated − convected − radiated`
//! holds step by step.

use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Temperature dependence of the oil's properties.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct OilTemperatureLaw {
    /// Temperature at which the reference damper's oil properties (density, viscosity, bulk
    /// modulus) hold, °C. Assumed 40 °C, the ISO 3448 reference temperature of viscosity grades:
    /// the reference damper's 0.0392 Pa·s / 830 kg/m³ = 47.2 mm²/s lies in the ISO VG 46 band
    /// (41.4–50.6 mm²/s).
    pub reference_temperature_c: f64,
    /// Second point of the Walther fit: temperature, °C (ISO / ASTM D2270 use 100 °C).
    pub second_point_temperature_c: f64,
    /// Kinematic viscosity at the second point, mm²/s. 6.8 mm²/s: an ISO VG 46 mineral
    /// hydraulic oil of viscosity index ≈ 100 (ASTM D2270: VI 100 at 46 mm²/s / 40 °C gives
    /// 6.8 mm²/s at 100 °C; e.g. the Shell Tellus S2 M 46 data sheet: 46 / 6.7 mm²/s, VI 98).
    pub second_point_viscosity_mm2_per_s: f64,
    /// Volumetric thermal expansion coefficient α, 1/K. 6.5e-4: mineral oils of density
    /// 830–880 kg/m³ (ASTM D1250 / API tables give 6.3–7.0e-4 /K). ASSUMED typical.
    pub expansion_per_k: f64,
    /// Temperature coefficient γ of the liquid bulk modulus, 1/K: 0.0055 (the isothermal
    /// bulk modulus of mineral oils falls ≈ 0.5–0.6 % per K, Hayward's measurements as quoted in
    /// Totten, *Handbook of Hydraulic Fluid Technology*, ch. 6). ASSUMED typical.
    pub bulk_modulus_coefficient_per_k: f64,
}

impl Default for OilTemperatureLaw {
    fn default() -> Self {
        Self {
            reference_temperature_c: 40.0,
            second_point_temperature_c: 100.0,
            second_point_viscosity_mm2_per_s: 6.8,
            expansion_per_k: 6.5e-4,
            bulk_modulus_coefficient_per_k: 0.0055,
        }
    }
}

impl Validate for OilTemperatureLaw {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(
            path,
            "reference_temperature_c",
            self.reference_temperature_c,
            -40.0,
            150.0,
        )?;
        // The absolute range (what an FMU's model description states), then the relation.
        validate::in_range(
            path,
            "second_point_temperature_c",
            self.second_point_temperature_c,
            -30.0,
            200.0,
        )?;
        if !(self.second_point_temperature_c.is_finite()
            && self.second_point_temperature_c > self.reference_temperature_c + 10.0
            && self.second_point_temperature_c < 200.0)
        {
            return Err(ConfigError::new(
                validate::join(path, "second_point_temperature_c"),
                self.second_point_temperature_c,
                "must exceed reference_temperature_c by 10 K and be < 200",
            ));
        }
        validate::in_range(
            path,
            "second_point_viscosity_mm2_per_s",
            self.second_point_viscosity_mm2_per_s,
            0.5,
            1e4,
        )?;
        validate::in_range(path, "expansion_per_k", self.expansion_per_k, 0.0, 2e-3)?;
        validate::in_range(
            path,
            "bulk_modulus_coefficient_per_k",
            self.bulk_modulus_coefficient_per_k,
            0.0,
            0.02,
        )
    }
}

/// `log10 log10(ν + 0.7)` of ASTM D341.
fn walther_y(nu_mm2_per_s: f64) -> f64 {
    (nu_mm2_per_s + 0.7).log10().log10()
}

/// Walther constants `(A, B)` through `(T1, ν1)` and `(T2, ν2)`, °C and mm²/s.
pub fn walther_constants(t1_c: f64, nu1: f64, t2_c: f64, nu2: f64) -> (f64, f64) {
    let (x1, x2) = ((t1_c + 273.15).log10(), (t2_c + 273.15).log10());
    let b = (walther_y(nu1) - walther_y(nu2)) / (x2 - x1);
    (walther_y(nu1) + b * x1, b)
}

/// Kinematic viscosity at `t_c` from the Walther constants, mm²/s.
pub fn walther_viscosity_mm2_per_s(a: f64, b: f64, t_c: f64) -> f64 {
    10f64.powf(10f64.powf(a - b * (t_c + 273.15).log10())) - 0.7
}

/// Thermal model of the damper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ThermalParams {
    /// Oil (and damper) temperature at the start, °C. Default 40 °C: the reference temperature
    /// at which the damper is calibrated.
    pub initial_temperature_c: f64,
    /// Ambient air temperature, °C. Default 40 °C (= the initial temperature: a run starting
    /// in equilibrium); scenarios set their own.
    pub ambient_temperature_c: f64,
    /// Whether the dissipated power heats the damper (`false`: the temperature stays at
    /// `initial_temperature_c`, as on a temperature-controlled bench; bench points set this).
    pub heating: bool,
    /// Air speed across the damper body besides the vehicle's own motion, m/s (a fan on a
    /// bench, a head wind; 0: none). The air speed the convection sees is this plus
    /// `air_speed_fraction_of_vehicle_speed` × `vehicle_speed_m_per_s`.
    pub air_speed_m_per_s: f64,
    /// Speed of the vehicle the damper rides on, m/s. Set by the orchestrator from the scenario's
    /// vehicle (the locomotive's speed; 0 for the bench rig and the test bogie, which stand
    /// still); a host of the exported FMU sets it itself.
    pub vehicle_speed_m_per_s: f64,
    /// Air speed across the damper body as a fraction of the vehicle speed. ASSUMED 0.5: the flow
    /// between a train's underbody and the track is Couette-like (Jönsson, Wagner & Loose 2014,
    /// PIV of the underfloor flow of generic high-speed trains; Baker 2010, *The flow around high
    /// speed trains*, J. Wind Eng. Ind. Aerodyn. 98), the air at rest against the track and moving
    /// with the train at the underbody, so a body halfway between them sees about half the
    /// train speed; the bogie's own sheltering is not known. docs/validation.md shows the oil
    /// temperature's dependence on it (0.25 and 0.75).
    pub air_speed_fraction_of_vehicle_speed: f64,
    /// Emissivity of the body's surface for radiation to the surroundings. ASSUMED 0.9: painted
    /// or coated steel (paints 0.90–0.98 in Incropera & DeWitt, Table A.11); the surroundings
    /// (bogie, track, carbody underside) are taken at the ambient temperature.
    pub emissivity: f64,
    /// Mass of the pressure (inner) tube, kg. ASSUMED 1.5 kg (steel, Ø 76 × 3 mm × 0.34 m ≈
    /// 1.9 kg less the ports).
    pub inner_tube_mass_kg: f64,
    /// Mass of the outer tube, end fittings and housing, kg. ASSUMED 3.5 kg.
    pub housing_mass_kg: f64,
    /// Specific heat of the steel parts, J/(kg·K): 460 (carbon steel).
    pub steel_specific_heat_j_per_kg_k: f64,
    /// Specific heat of the oil, J/(kg·K): 1900 (mineral oil at 40 °C).
    pub oil_specific_heat_j_per_kg_k: f64,
    /// Outer diameter of the damper body, m. ASSUMED 0.10 m (around the ≈ 90 mm reservoir).
    pub outer_diameter_m: f64,
    /// Convecting surface of the body, m². ASSUMED 0.16 m² (π · 0.1 m · 0.5 m).
    pub surface_area_m2: f64,
    /// Natural-convection coefficient, W/(m²·K). ASSUMED 6 (horizontal cylinder of 0.1 m at a
    /// few ten K above ambient).
    pub natural_convection_w_per_m2_k: f64,
}

impl Default for ThermalParams {
    fn default() -> Self {
        Self {
            initial_temperature_c: 40.0,
            ambient_temperature_c: 40.0,
            heating: true,
            air_speed_m_per_s: 0.0,
            vehicle_speed_m_per_s: 0.0,
            air_speed_fraction_of_vehicle_speed: 0.5,
            emissivity: 0.9,
            inner_tube_mass_kg: 1.5,
            housing_mass_kg: 3.5,
            steel_specific_heat_j_per_kg_k: 460.0,
            oil_specific_heat_j_per_kg_k: 1900.0,
            outer_diameter_m: 0.10,
            surface_area_m2: 0.16,
            natural_convection_w_per_m2_k: 6.0,
        }
    }
}

impl Validate for ThermalParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(
            path,
            "initial_temperature_c",
            self.initial_temperature_c,
            -40.0,
            120.0,
        )?;
        validate::in_range(
            path,
            "ambient_temperature_c",
            self.ambient_temperature_c,
            -50.0,
            60.0,
        )?;
        validate::in_range(
            path,
            "air_speed_m_per_s",
            self.air_speed_m_per_s,
            0.0,
            120.0,
        )?;
        validate::in_range(
            path,
            "vehicle_speed_m_per_s",
            self.vehicle_speed_m_per_s,
            0.0,
            150.0,
        )?;
        validate::in_range(
            path,
            "air_speed_fraction_of_vehicle_speed",
            self.air_speed_fraction_of_vehicle_speed,
            0.0,
            1.5,
        )?;
        validate::in_range(path, "emissivity", self.emissivity, 0.0, 1.0)?;
        validate::in_range(
            path,
            "inner_tube_mass_kg",
            self.inner_tube_mass_kg,
            0.0,
            100.0,
        )?;
        validate::in_range(path, "housing_mass_kg", self.housing_mass_kg, 0.0, 100.0)?;
        validate::in_range(
            path,
            "steel_specific_heat_j_per_kg_k",
            self.steel_specific_heat_j_per_kg_k,
            100.0,
            2000.0,
        )?;
        validate::in_range(
            path,
            "oil_specific_heat_j_per_kg_k",
            self.oil_specific_heat_j_per_kg_k,
            500.0,
            5000.0,
        )?;
        validate::in_range(path, "outer_diameter_m", self.outer_diameter_m, 0.01, 1.0)?;
        validate::in_range(path, "surface_area_m2", self.surface_area_m2, 1e-3, 10.0)?;
        validate::in_range(
            path,
            "natural_convection_w_per_m2_k",
            self.natural_convection_w_per_m2_k,
            0.0,
            100.0,
        )
    }
}

/// The Stefan–Boltzmann constant, W/(m²·K⁴) (CODATA 2018, exact in the SI).
pub const STEFAN_BOLTZMANN_W_PER_M2_K4: f64 = 5.670_374_419e-8;

impl ThermalParams {
    /// The air speed across the body, m/s: `air_speed_m_per_s` plus the fraction of the
    /// vehicle's speed.
    pub fn effective_air_speed_m_per_s(&self) -> f64 {
        self.air_speed_m_per_s
            + self.air_speed_fraction_of_vehicle_speed * self.vehicle_speed_m_per_s
    }

    /// Radiation coefficient `h_r = ε σ (T² + T_amb²)(T + T_amb)` at the body temperature
    /// `t_c`, W/(m²·K): radiation `ε σ (T⁴ − T_amb⁴)` written as `h_r (T − T_amb)`.
    pub fn radiation_coefficient_w_per_m2_k(&self, t_c: f64) -> f64 {
        let (t, ta) = (t_c + 273.15, self.ambient_temperature_c + 273.15);
        self.emissivity * STEFAN_BOLTZMANN_W_PER_M2_K4 * (t * t + ta * ta) * (t + ta)
    }

    /// Convection coefficient at the effective air speed, W/(m²·K): natural plus Hilpert's
    /// forced convection across a cylinder, air at 300 K (k 0.0263 W/(m·K), ν 1.59e-5 m²/s,
    /// Pr 0.707).
    pub fn convection_coefficient_w_per_m2_k(&self) -> f64 {
        let (k, nu, pr): (f64, f64, f64) = (0.0263, 1.59e-5, 0.707);
        let re = self.effective_air_speed_m_per_s() * self.outer_diameter_m / nu;
        if re < 0.4 {
            return self.natural_convection_w_per_m2_k;
        }
        // Incropera & DeWitt Table 7.2.
        let (c, m) = match re {
            r if r < 4.0 => (0.989, 0.330),
            r if r < 40.0 => (0.911, 0.385),
            r if r < 4000.0 => (0.683, 0.466),
            r if r < 40000.0 => (0.193, 0.618),
            _ => (0.027, 0.805),
        };
        self.natural_convection_w_per_m2_k
            + c * re.powf(m) * pr.powf(1.0 / 3.0) * k / self.outer_diameter_m
    }
}
