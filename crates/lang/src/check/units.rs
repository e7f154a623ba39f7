//! Units: the dimension of every component, carried through every expression.
//!
//! A dimension is a product of powers of the base units metre, second,
//! kilogram and radian (the radian is kept as a base unit so that an angle
//! and a length never mix). Exponents are kept in halves, so `sqrt` of a
//! squared quantity is exact. A number written without a unit is *bare*: it
//! takes the unit its context needs where quantities are added, compared or
//! chosen between (`norm(cmd.xy) > 0.1`, `1 + abs(cmd.xy)`), and is
//! dimensionless as a factor (`2 * z` is in metres). The schema's unit
//! strings and the units written after numbers (`0.6 m`, `0.5 m^2`,
//! `2 rad/s`) are read by the one parser here.

use std::fmt;

/// Base units, in the order of [`Dim`]'s exponents.
const BASE: [&str; 4] = ["m", "s", "kg", "rad"];

/// The largest exponent of a unit, in halves: `m^50`.
pub const MAX_HALVES: u8 = 100;

/// Why a power of a unit has no unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PowerProblem {
    Fractional,
    TooLarge,
}

/// Exponents (in halves) of m, s, kg, rad.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Dim([i8; 4]);

impl Dim {
    pub const ONE: Dim = Dim([0; 4]);
    pub const RAD: Dim = Dim([0, 0, 0, 2]);

    pub fn is_one(self) -> bool {
        self == Dim::ONE
    }

    /// The product's unit, if every exponent stays within the power 50 (a
    /// unit can be written up to `m^50`).
    pub fn times(self, other: Dim) -> Option<Dim> {
        let mut out = [0i8; 4];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.0[i]
                .checked_add(other.0[i])
                .filter(|h| h.unsigned_abs() <= MAX_HALVES)?;
        }
        Some(Dim(out))
    }

    pub fn inverse(self) -> Option<Dim> {
        let mut out = [0i8; 4];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.0[i].checked_neg()?;
        }
        Some(Dim(out))
    }

    /// `self ^ power`, if every exponent stays a whole number of halves
    /// within the power 50.
    pub fn pow(self, power: f64) -> Option<Dim> {
        self.checked_pow(power).ok()
    }

    /// `self ^ power`, or why it has no unit: a fractional exponent, or one
    /// beyond the power 50.
    pub fn checked_pow(self, power: f64) -> Result<Dim, PowerProblem> {
        let mut out = [0i8; 4];
        for (i, o) in out.iter_mut().enumerate() {
            let halves = self.0[i] as f64 * power;
            if halves.fract() != 0.0 {
                return Err(PowerProblem::Fractional);
            }
            if halves.abs() > f64::from(MAX_HALVES) {
                return Err(PowerProblem::TooLarge);
            }
            *o = halves as i8;
        }
        Ok(Dim(out))
    }

    /// The same dimension with the radian left out.
    pub fn without_rad(self) -> Dim {
        let mut e = self.0;
        e[3] = 0;
        Dim(e)
    }

    /// Whether it has a length or a mass in it.
    fn has_length_or_mass(self) -> bool {
        self.0[0] != 0 || self.0[2] != 0
    }

    /// Whether this is an angle or a pure number (what `sin` and `wrap` take).
    pub fn is_angle_or_one(self) -> bool {
        self == Dim::RAD || self.is_one()
    }
}

/// The unit of one component, as far as the checker knows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    /// A number written without a unit (or computed from such numbers alone).
    Bare,
    Of(Dim),
}

impl Unit {
    pub const ONE: Unit = Unit::Of(Dim::ONE);

    /// The dimension, with a bare number read as dimensionless.
    pub fn dim(self) -> Dim {
        match self {
            Unit::Bare => Dim::ONE,
            Unit::Of(d) => d,
        }
    }

    /// Dimensionless, or bare.
    pub fn is_one(self) -> bool {
        self.dim().is_one()
    }

    /// The unit of `a` and `b` where they must agree (a sum, a comparison,
    /// two branches): a bare number takes the other's unit. Quantities
    /// with a length or a mass that differ only in radians agree, without
    /// the radian: an angle that multiplied a length has left it a length
    /// (`ω r` is m/s, `ω × v` m/s^2, as in SI, where the radian is 1). An
    /// angle and a pure number still differ, and so do an angle and a length.
    pub fn agree(a: Unit, b: Unit) -> Result<Unit, (Dim, Dim)> {
        match (a, b) {
            (Unit::Bare, u) | (u, Unit::Bare) => Ok(u),
            (Unit::Of(x), Unit::Of(y)) if x == y => Ok(a),
            (Unit::Of(x), Unit::Of(y))
                if x.without_rad() == y.without_rad() && x.has_length_or_mass() =>
            {
                Ok(Unit::Of(x.without_rad()))
            }
            (Unit::Of(x), Unit::Of(y)) => Err((x, y)),
        }
    }

    /// The unit of a product; bare factors are dimensionless.
    pub fn times(a: Unit, b: Unit) -> Unit {
        Unit::checked_times(a, b).unwrap_or(Unit::Bare)
    }

    pub fn over(a: Unit, b: Unit) -> Unit {
        Unit::checked_over(a, b).unwrap_or(Unit::Bare)
    }

    /// The unit of a product, `None` if an exponent passes the power 50.
    pub fn checked_times(a: Unit, b: Unit) -> Option<Unit> {
        match (a, b) {
            (Unit::Bare, Unit::Bare) => Some(Unit::Bare),
            _ => a.dim().times(b.dim()).map(Unit::Of),
        }
    }

    /// The unit of a quotient, `None` if an exponent passes the power 50.
    pub fn checked_over(a: Unit, b: Unit) -> Option<Unit> {
        match (a, b) {
            (Unit::Bare, Unit::Bare) => Some(Unit::Bare),
            _ => b
                .dim()
                .inverse()
                .and_then(|inv| a.dim().times(inv))
                .map(Unit::Of),
        }
    }

    /// The unit of a function whose result is a pure number: bare stays bare.
    pub fn number_like(a: Unit) -> Unit {
        match a {
            Unit::Bare => Unit::Bare,
            Unit::Of(_) => Unit::ONE,
        }
    }
}

impl fmt::Display for Dim {
    /// `m/s`, `rad/s`, `N m`, `m^2`, `1`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut e = self.0;
        let mut up: Vec<String> = Vec::new();
        let mut down: Vec<String> = Vec::new();
        // A force: kg m s^-2 reads as N.
        if e[2] == 2 && e[0] >= 2 && e[1] <= -4 {
            up.push("N".into());
            e[2] -= 2;
            e[0] -= 2;
            e[1] += 4;
        }
        let power = |name: &str, halves: i8| {
            let p = halves.abs() as f64 / 2.0;
            if p == 1.0 {
                name.to_string()
            } else {
                format!("{name}^{p}")
            }
        };
        for (i, name) in BASE.iter().enumerate() {
            match e[i] {
                0 => {}
                h if h > 0 => up.push(power(name, h)),
                h => down.push(power(name, h)),
            }
        }
        let numerator = if up.is_empty() {
            "1".to_string()
        } else {
            up.join(" ")
        };
        match down.len() {
            0 => f.write_str(&numerator),
            _ => write!(f, "{numerator}/{}", down.join("/")),
        }
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unit::Bare => f.write_str("a bare number"),
            Unit::Of(d) => d.fmt(f),
        }
    }
}

/// The dimension of one unit name.
fn named(name: &str) -> Option<Dim> {
    Some(match name {
        "1" => Dim::ONE,
        "m" => Dim([2, 0, 0, 0]),
        "s" => Dim([0, 2, 0, 0]),
        "kg" => Dim([0, 0, 2, 0]),
        "rad" => Dim::RAD,
        "N" => Dim([2, -4, 2, 0]),
        _ => return None,
    })
}

/// The unit names a spec may write after a number.
pub const UNIT_NAMES: &[&str] = &["m", "s", "kg", "N", "rad"];

/// Reads a unit: factors `NAME` or `NAME^P` (P a whole number, maybe
/// negative) multiplied by spaces or `*`, each factor after a `/` divided
/// (`kg m/s^2`, `N m`, `rad/s`, `m^2`, `1`).
pub fn parse(text: &str) -> Result<Dim, String> {
    let mut dim = Dim::ONE;
    let mut divide = false;
    let mut rest = text.trim();
    if rest.is_empty() {
        return Err("the unit is empty".into());
    }
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix('/') {
            divide = true;
            rest = r.trim_start();
            continue;
        }
        if let Some(r) = rest.strip_prefix('*') {
            rest = r.trim_start();
            continue;
        }
        let end = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let name = &rest[..end];
        let Some(mut factor) = named(name) else {
            return Err(format!(
                "`{name}` is not a unit (the units are {})",
                UNIT_NAMES.join(", ")
            ));
        };
        rest = &rest[end..];
        if let Some(r) = rest.strip_prefix('^') {
            let digits = r
                .find(|c: char| !(c.is_ascii_digit() || c == '-'))
                .unwrap_or(r.len());
            let power: i32 = r[..digits]
                .parse()
                .map_err(|_| format!("`^{}` is not a whole power", &r[..digits]))?;
            factor = factor
                .pow(power as f64)
                .ok_or_else(|| format!("the power {power} is too large"))?;
            rest = &r[digits..];
        }
        if divide {
            factor = factor.inverse().ok_or("the unit is too large")?;
            divide = false;
        }
        dim = dim.times(factor).ok_or("the unit is too large")?;
        rest = rest.trim_start();
    }
    if divide {
        return Err("a `/` with nothing after it".into());
    }
    Ok(dim)
}

/// The units of a schema signal's `width` components: one unit for all, or
/// one per component separated by commas (`m/s, m/s, rad/s`).
pub fn parse_signal_units(text: &str, width: usize) -> Result<Vec<Unit>, String> {
    let parts: Vec<&str> = text.split(',').collect();
    let dims: Vec<Dim> = parts.iter().map(|p| parse(p)).collect::<Result<_, _>>()?;
    match dims.len() {
        1 => Ok(vec![Unit::Of(dims[0]); width]),
        n if n == width => Ok(dims.into_iter().map(Unit::Of).collect()),
        n => Err(format!("{n} units for {width} components")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_radian_beside_a_length_agrees_with_the_length_alone() {
        let unit = |text: &str| Unit::Of(parse(text).unwrap());
        // `ω.z * r - v.y`: m rad/s against m/s.
        assert_eq!(Unit::agree(unit("m rad/s"), unit("m/s")), Ok(unit("m/s")));
        assert_eq!(
            Unit::agree(unit("N m s"), unit("N m s/rad")),
            Ok(unit("N m s"))
        );
        // An angle is not a number, nor a length.
        assert!(Unit::agree(unit("rad"), Unit::ONE).is_err());
        assert!(Unit::agree(unit("rad"), unit("m")).is_err());
        assert!(Unit::agree(unit("rad/s"), unit("1/s")).is_err());
        assert!(Unit::agree(unit("m rad"), unit("m^2")).is_err());
    }

    #[test]
    fn units_parse_and_print_back() {
        for (text, shown) in [
            ("m", "m"),
            ("m/s", "m/s"),
            ("rad/s", "rad/s"),
            ("N m", "N m"),
            ("kg m/s^2", "N"),
            ("m^2", "m^2"),
            ("1", "1"),
            ("rad^2/s^2", "rad^2/s^2"),
            ("s^-1", "1/s"),
        ] {
            assert_eq!(parse(text).unwrap().to_string(), shown, "{text}");
        }
        assert!(parse("furlong").unwrap_err().contains("not a unit"));
        assert!(parse("m/").is_err());
        assert_eq!(parse("m").unwrap().pow(0.5).unwrap().to_string(), "m^0.5");
    }

    #[test]
    fn bare_numbers_take_the_unit_their_context_needs() {
        let m = Unit::Of(parse("m").unwrap());
        let s = Unit::Of(parse("s").unwrap());
        assert_eq!(Unit::agree(Unit::Bare, m), Ok(m));
        assert!(Unit::agree(m, s).is_err());
        assert_eq!(Unit::times(Unit::Bare, m), m);
        assert_eq!(Unit::times(Unit::Bare, Unit::Bare), Unit::Bare);
        assert_eq!(Unit::over(m, s).to_string(), "m/s");
        assert_eq!(
            parse_signal_units("m/s, m/s, rad/s", 3).unwrap()[2].to_string(),
            "rad/s"
        );
    }
}
