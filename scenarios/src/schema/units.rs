//! The units of every reported quantity, derived from the scene's declared `units`.
//!
//! A scene states its length, time and mass units (`units: (length: "µm", time: "µs", mass:
//! "pg")`); every other unit follows by dimensional analysis: velocity $L/T$, force
//! $M L/T^2$, energy $M L^2/T^2$, density $M/L^3$, force density $M/(L^2 T^2)$, kinematic
//! viscosity $L^2/T$. A scene that declares none (the default `"1"` for each) is in
//! *simulation units*: its numbers carry no physical unit, and the reports say so and write
//! the base dimensions as the symbols `L`, `T` and `M` instead of inventing µm.
//!
//! ```
//! use oif_scenarios::spec::UnitsSpec;
//! use oif_scenarios::units::Units;
//! let u = Units::new(&UnitsSpec { length: "µm".into(), time: "µs".into(), mass: "pg".into() });
//! assert_eq!(u.force(), "pg µm/µs^2");
//! assert_eq!(Units::new(&UnitsSpec::default()).velocity(), "L/T");
//! ```

use crate::spec::UnitsSpec;
use serde_json::{Value, json};

/// The scene's unit system and the units derived from it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Units {
    length: String,
    time: String,
    mass: String,
    /// Whether the scene declared no unit at all (every base unit `"1"`).
    simulation: bool,
}

/// A dimensionless quantity (ratios, qualities, counts).
pub const ONE: &str = "1";

impl Units {
    /// The units of a scene's `units` section.
    pub fn new(spec: &UnitsSpec) -> Self {
        let base = |declared: &str, symbol: &str| {
            if declared.trim() == "1" || declared.trim().is_empty() {
                symbol.to_owned()
            } else {
                declared.trim().to_owned()
            }
        };
        Self {
            length: base(&spec.length, "L"),
            time: base(&spec.time, "T"),
            mass: base(&spec.mass, "M"),
            simulation: [&spec.length, &spec.time, &spec.mass]
                .iter()
                .all(|u| u.trim() == "1" || u.trim().is_empty()),
        }
    }

    /// Length.
    pub fn length(&self) -> String {
        self.length.clone()
    }
    /// Area.
    pub fn area(&self) -> String {
        format!("{}^2", self.length)
    }
    /// Volume.
    pub fn volume(&self) -> String {
        format!("{}^3", self.length)
    }
    /// Time.
    pub fn time(&self) -> String {
        self.time.clone()
    }
    /// Mass.
    pub fn mass(&self) -> String {
        self.mass.clone()
    }
    /// Velocity.
    pub fn velocity(&self) -> String {
        format!("{}/{}", self.length, self.time)
    }
    /// Force.
    pub fn force(&self) -> String {
        format!("{} {}/{}^2", self.mass, self.length, self.time)
    }
    /// Energy.
    pub fn energy(&self) -> String {
        format!("{} {}^2/{}^2", self.mass, self.length, self.time)
    }
    /// Mass density.
    pub fn density(&self) -> String {
        format!("{}/{}^3", self.mass, self.length)
    }
    /// Force per volume.
    pub fn force_density(&self) -> String {
        format!("{}/({}^2 {}^2)", self.mass, self.length, self.time)
    }
    /// Kinematic viscosity.
    pub fn kinematic_viscosity(&self) -> String {
        format!("{}^2/{}", self.length, self.time)
    }

    /// A time with its unit, for messages: at most 9 significant digits, so that the rounding
    /// of `steps × dt` does not show (`1000 µs`, not `1000.0000000001`; `100 T` in
    /// simulation units).
    pub fn time_text(&self, t: f64) -> String {
        let digits = format!("{t:.8e}").parse::<f64>().unwrap_or(t);
        format!("{digits} {}", self.time)
    }

    /// The `units` object of `summary.json`: the three base units and the system.
    pub fn json(&self) -> Value {
        let system = if self.simulation {
            "simulation units: the scene declares no physical units; L, T and M stand for its \
             length, time and mass units"
        } else {
            "physical units as declared by the scene"
        };
        json!({
            "length": self.length,
            "time": self.time,
            "mass": self.mass,
            "system": system,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partly_declared_system_keeps_the_declared_units_and_symbols_the_rest() {
        let u = Units::new(&UnitsSpec {
            length: "m".into(),
            time: "1".into(),
            mass: "kg".into(),
        });
        assert_eq!(u.velocity(), "m/T");
        assert_eq!(u.time_text(0.1 + 0.2), "0.3 T");
        assert_eq!(u.time_text(1e-7), "0.0000001 T");
        assert_eq!(u.density(), "kg/m^3");
        assert!(u.json()["system"].as_str().unwrap().starts_with("physical"));
        let s = Units::new(&UnitsSpec::default());
        assert!(
            s.json()["system"]
                .as_str()
                .unwrap()
                .starts_with("simulation")
        );
        assert_eq!(s.energy(), "M L^2/T^2");
    }
}
