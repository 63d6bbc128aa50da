//! The shape of the method registries: each family of formulations (kernel,
//! equation of state, boundary, integrator, viscosity, density treatment,
//! density diffusion, regularisation) lists its methods as [`MethodSpec`]s:
//! the name a scene writes, one line about it, and its parameters with
//! default, unit and range. The CLI's `sph list`, the scene validation and
//! the conformance tests read these lists, so registering a method is what
//! makes it usable and tested.
//!
//! A method's spec lives in the method's own file (an associated `SPEC`
//! constant), and its crate's registry names the type once; the name itself
//! is written only in the spec.
//!
//! ```
//! use sph_core::registry::{parse_params, MethodSpec, ParamSpec, RawValue};
//! const SPEC: MethodSpec = MethodSpec {
//!     name: "artificial",
//!     description: "Monaghan artificial viscosity",
//!     params: &[ParamSpec::number("alpha", "1", "linear coefficient", 0.1, 0.0, 10.0)],
//! };
//! let p = parse_params("methods.viscosity", &SPEC, &[("alpha", RawValue::Number(0.2))]).unwrap();
//! assert_eq!(p.number("alpha"), 0.2);
//! let e = parse_params("methods.viscosity", &SPEC, &[("nu", RawValue::Number(1e-6))]).unwrap_err();
//! assert!(e.to_string().contains("methods.viscosity.nu"));
//! ```

use std::fmt;

use crate::{Result, SphError};

/// What a parameter's value may be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamKind {
    /// A finite number in `[lo, hi]`.
    Number {
        /// Smallest allowed value.
        lo: f64,
        /// Largest allowed value.
        hi: f64,
    },
    /// A whole number in `[lo, hi]`.
    Integer {
        /// Smallest allowed value.
        lo: u64,
        /// Largest allowed value.
        hi: u64,
    },
    /// One of these names.
    Choice(&'static [&'static str]),
}

/// What a parameter is when a scene leaves it out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamDefault {
    /// This number.
    Number(f64),
    /// This name (for [`ParamKind::Choice`]).
    Name(&'static str),
    /// `null`: derived from the case, as the text says (e.g. "5 g H").
    Derived(&'static str),
    /// No default: the scene must give it.
    Required,
}

/// One parameter of a method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// Name, as written in a scene beside the method's name.
    pub name: &'static str,
    /// SI unit ("1" for a dimensionless number, "" for a name).
    pub unit: &'static str,
    /// One line about it.
    pub description: &'static str,
    /// Its allowed values.
    pub kind: ParamKind,
    /// Its default.
    pub default: ParamDefault,
}

impl ParamSpec {
    /// A number with a default.
    pub const fn number(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
        default: f64,
        lo: f64,
        hi: f64,
    ) -> Self {
        Self {
            name,
            unit,
            description,
            kind: ParamKind::Number { lo, hi },
            default: ParamDefault::Number(default),
        }
    }

    /// A number the scene must give.
    pub const fn required(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
        lo: f64,
        hi: f64,
    ) -> Self {
        Self { name, unit, description, kind: ParamKind::Number { lo, hi }, default: ParamDefault::Required }
    }

    /// A number whose `null` (the default) means a value derived from the
    /// case, as `derived` says.
    pub const fn derived(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
        derived: &'static str,
        lo: f64,
        hi: f64,
    ) -> Self {
        Self {
            name,
            unit,
            description,
            kind: ParamKind::Number { lo, hi },
            default: ParamDefault::Derived(derived),
        }
    }

    /// A whole number with a default.
    pub const fn integer(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
        default: u64,
        lo: u64,
        hi: u64,
    ) -> Self {
        Self {
            name,
            unit,
            description,
            kind: ParamKind::Integer { lo, hi },
            default: ParamDefault::Number(default as f64),
        }
    }

    /// One of `options`, `default` first if left out.
    pub const fn choice(
        name: &'static str,
        description: &'static str,
        default: &'static str,
        options: &'static [&'static str],
    ) -> Self {
        Self {
            name,
            unit: "",
            description,
            kind: ParamKind::Choice(options),
            default: ParamDefault::Name(default),
        }
    }

    /// The default as a scene would write it.
    pub fn default_value(&self) -> RawValue {
        match self.default {
            ParamDefault::Number(x) => RawValue::Number(x),
            ParamDefault::Name(s) => RawValue::Name(s.to_string()),
            ParamDefault::Derived(_) | ParamDefault::Required => RawValue::Null,
        }
    }

    /// The allowed values and the default, in words (for `sph list` and
    /// the docs).
    pub fn describe_range(&self) -> String {
        let range = match self.kind {
            ParamKind::Number { lo, hi } => format!("{} to {}", num(lo), num(hi)),
            ParamKind::Integer { lo, hi } => format!("{lo} to {hi} (whole)"),
            ParamKind::Choice(options) => options.join(" | "),
        };
        let default = match self.default {
            ParamDefault::Number(x) => num(x),
            ParamDefault::Name(s) => s.to_string(),
            ParamDefault::Derived(why) => format!("null = {why}"),
            ParamDefault::Required => "required".into(),
        };
        format!("{range}; default {default}")
    }

    fn check(&self, field: &str, v: &RawValue) -> Result<ParamValue> {
        let field = format!("{field}.{}", self.name);
        match (&self.kind, v) {
            (_, RawValue::Null) => match self.default {
                ParamDefault::Derived(_) => Ok(ParamValue::Derived),
                ParamDefault::Required => Err(SphError::invalid(field, "null", "required: give a number")),
                _ => Ok(self.resolve_default()),
            },
            (ParamKind::Number { lo, hi }, RawValue::Number(x)) => {
                if x.is_finite() && *x >= *lo && *x <= *hi {
                    Ok(ParamValue::Number(*x))
                } else {
                    Err(SphError::invalid(
                        field,
                        num(*x),
                        format!(
                            "must be in [{}, {}] ({}, {})",
                            num(*lo),
                            num(*hi),
                            self.unit,
                            self.description
                        ),
                    ))
                }
            }
            (ParamKind::Integer { lo, hi }, RawValue::Number(x)) => {
                if x.fract() == 0.0 && *x >= *lo as f64 && *x <= *hi as f64 {
                    Ok(ParamValue::Number(*x))
                } else {
                    Err(SphError::invalid(
                        field,
                        x,
                        format!("must be a whole number from {lo} to {hi} ({})", self.description),
                    ))
                }
            }
            (ParamKind::Choice(options), RawValue::Name(s)) => {
                if options.contains(&s.as_str()) {
                    Ok(ParamValue::Name(s.clone()))
                } else {
                    Err(SphError::invalid(
                        field,
                        format!("\"{s}\""),
                        format!("unknown name; known: {}", options.join(", ")),
                    ))
                }
            }
            (ParamKind::Choice(options), other) => {
                Err(SphError::invalid(field, other, format!("must be one of: {}", options.join(", "))))
            }
            (_, other) => {
                Err(SphError::invalid(field, other, format!("must be a number ({})", self.description)))
            }
        }
    }

    fn resolve_default(&self) -> ParamValue {
        match self.default {
            ParamDefault::Number(x) => ParamValue::Number(x),
            ParamDefault::Name(s) => ParamValue::Name(s.to_string()),
            ParamDefault::Derived(_) | ParamDefault::Required => ParamValue::Derived,
        }
    }
}

/// A type that is a registered method: its spec lives with it.
pub trait Registered {
    /// Name, description and parameters.
    const SPEC: MethodSpec;
}

/// A number as a message shows it: short, in exponent form when large or
/// small.
fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-3..1e5).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A registered method: its name, what it is, its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodSpec {
    /// The name a scene writes.
    pub name: &'static str,
    /// One line: what it is, with its paper.
    pub description: &'static str,
    /// Its parameters, written beside its name in a scene.
    pub params: &'static [ParamSpec],
}

impl MethodSpec {
    /// The parameter called `name`.
    pub fn param(&self, name: &str) -> Option<&ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }
}

/// A parameter value as a scene gives it (before checking).
#[derive(Debug, Clone, PartialEq)]
pub enum RawValue {
    /// A number.
    Number(f64),
    /// A name (string).
    Name(String),
    /// `null`.
    Null,
    /// Anything else (a list, an object, a boolean), described.
    Other(String),
}

impl fmt::Display for RawValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RawValue::Number(x) => write!(f, "{x}"),
            RawValue::Name(s) => write!(f, "\"{s}\""),
            RawValue::Null => write!(f, "null"),
            RawValue::Other(s) => write!(f, "{s}"),
        }
    }
}

/// A checked parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// A number in range.
    Number(f64),
    /// A known name.
    Name(String),
    /// `null` for a parameter derived from the case.
    Derived,
}

/// The checked parameters of one method: every parameter of its spec, in
/// spec order, the scene's value or the default.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamValues {
    /// The method.
    pub spec: MethodSpec,
    values: Vec<ParamValue>,
}

impl ParamValues {
    /// The defaults of `spec` (required parameters as [`ParamValue::Derived`]).
    pub fn defaults(spec: &MethodSpec) -> Self {
        Self { spec: *spec, values: spec.params.iter().map(ParamSpec::resolve_default).collect() }
    }

    fn get(&self, name: &str) -> &ParamValue {
        let k = self.spec.params.iter().position(|p| p.name == name).unwrap_or_else(|| {
            panic!("`{}` has no parameter `{name}` (a bug in its constructor)", self.spec.name)
        });
        &self.values[k]
    }

    /// A number parameter. Panics if `name` is not a number parameter of
    /// the spec or has no value: a constructor bug, not a user error (the
    /// values were checked against the same spec).
    pub fn number(&self, name: &str) -> f64 {
        match self.get(name) {
            ParamValue::Number(x) => *x,
            other => panic!("parameter `{name}` of `{}` is {other:?}, not a number", self.spec.name),
        }
    }

    /// A number parameter whose `null` means derived from the case.
    pub fn optional(&self, name: &str) -> Option<f64> {
        match self.get(name) {
            ParamValue::Number(x) => Some(*x),
            ParamValue::Derived => None,
            other => panic!("parameter `{name}` of `{}` is {other:?}, not a number", self.spec.name),
        }
    }

    /// A choice parameter.
    pub fn name(&self, name: &str) -> &str {
        match self.get(name) {
            ParamValue::Name(s) => s,
            other => panic!("parameter `{name}` of `{}` is {other:?}, not a name", self.spec.name),
        }
    }

    /// Each parameter with its value, in spec order.
    pub fn iter(&self) -> impl Iterator<Item = (&ParamSpec, &ParamValue)> {
        self.spec.params.iter().zip(&self.values)
    }
}

/// Look up `name` in `family` (the methods of one registry); the error,
/// naming `field`, lists the known names.
pub fn find<'a>(field: &str, family: &'a [MethodSpec], name: &str) -> Result<&'a MethodSpec> {
    family.iter().find(|m| m.name == name).ok_or_else(|| {
        let known: Vec<&str> = family.iter().map(|m| m.name).collect();
        SphError::invalid(field, format!("\"{name}\""), format!("unknown name; known: {}", known.join(", ")))
    })
}

/// Check the parameters a scene gives for method `spec` at `field` (e.g.
/// `methods.viscosity`): every given name must be one of the method's
/// parameters (an error naming the field, the method and its parameters
/// otherwise) and every value in range; the missing ones take their
/// defaults.
pub fn parse_params(field: &str, spec: &MethodSpec, given: &[(&str, RawValue)]) -> Result<ParamValues> {
    for (k, (name, _)) in given.iter().enumerate() {
        if spec.param(name).is_none() {
            let known: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
            return Err(SphError::invalid(
                format!("{field}.{name}"),
                &given[k].1,
                format!(
                    "`{}` has no parameter `{name}`; {}",
                    spec.name,
                    if known.is_empty() {
                        "it takes none".to_string()
                    } else {
                        format!("it takes: {}", known.join(", "))
                    }
                ),
            ));
        }
        if given[..k].iter().any(|(n, _)| n == name) {
            return Err(SphError::invalid(format!("{field}.{name}"), &given[k].1, "given twice"));
        }
    }
    let values = spec
        .params
        .iter()
        .map(|p| match given.iter().find(|(n, _)| *n == p.name) {
            Some((_, v)) => p.check(field, v),
            None => p.check(field, &RawValue::Null),
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(ParamValues { spec: *spec, values })
}

/// One family's methods as text, for `sph list` and the docs: each name,
/// its line, and each parameter with unit, range and default.
pub fn describe_family(title: &str, family: &[MethodSpec]) -> String {
    let mut s = format!("{title}:\n");
    for m in family {
        s.push_str(&format!("  {:<20} {}\n", m.name, m.description));
        for p in m.params {
            let unit =
                if p.unit.is_empty() || p.unit == "1" { String::new() } else { format!(" [{}]", p.unit) };
            s.push_str(&format!("      {}{unit}: {} ({})\n", p.name, p.description, p.describe_range()));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: MethodSpec = MethodSpec {
        name: "m",
        description: "a test method",
        params: &[
            ParamSpec::number("a", "1", "a number", 0.5, 0.0, 1.0),
            ParamSpec::required("b", "m", "a required number", 0.0, 10.0),
            ParamSpec::derived("c", "Pa", "a derived number", "from the case", 0.0, 1e9),
            ParamSpec::choice("d", "a choice", "x", &["x", "y"]),
            ParamSpec::integer("e", "1", "a count", 4, 1, 10),
        ],
    };

    #[test]
    fn defaults_fill_what_is_left_out() {
        let p = parse_params("f", &SPEC, &[("b", RawValue::Number(2.0))]).unwrap();
        assert_eq!(p.number("a"), 0.5);
        assert_eq!(p.number("b"), 2.0);
        assert_eq!(p.optional("c"), None);
        assert_eq!(p.name("d"), "x");
        assert_eq!(p.number("e"), 4.0);
    }

    #[test]
    fn every_bad_value_names_its_field() {
        let cases: Vec<(Vec<(&str, RawValue)>, &str)> = vec![
            (vec![], "f.b"),
            (vec![("b", RawValue::Number(11.0))], "f.b"),
            (vec![("b", RawValue::Number(1.0)), ("a", RawValue::Number(f64::NAN))], "f.a"),
            (vec![("b", RawValue::Number(1.0)), ("d", RawValue::Name("z".into()))], "f.d"),
            (vec![("b", RawValue::Number(1.0)), ("d", RawValue::Number(1.0))], "f.d"),
            (vec![("b", RawValue::Number(1.0)), ("e", RawValue::Number(2.5))], "f.e"),
            (vec![("b", RawValue::Name("one".into()))], "f.b"),
            (vec![("b", RawValue::Number(1.0)), ("zz", RawValue::Number(1.0))], "f.zz"),
            (vec![("b", RawValue::Number(1.0)), ("b", RawValue::Number(1.0))], "f.b"),
        ];
        for (given, field) in cases {
            let e = parse_params("f", &SPEC, &given).unwrap_err().to_string();
            assert!(e.contains(&format!("`{field}`")), "{given:?}: {e}");
        }
    }

    #[test]
    fn an_unknown_method_lists_the_known_ones() {
        let e = find("methods.x", &[SPEC], "n").unwrap_err().to_string();
        assert!(e.contains("methods.x") && e.contains("known: m"), "{e}");
    }
}
