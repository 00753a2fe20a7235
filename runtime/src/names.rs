//! The names of choices (integration method, switching policy, backend) as written in files,
//! on the command line, in summaries and in the docs: one spelling each, given by the type's
//! `Display` and read back by its `FromStr` and its serde `Deserialize`.

use std::fmt;

/// A choice among named values (the unit variants of an enum, or variants whose data has a
/// default): each has one name, the one of files, CLI, summary and docs.
pub trait Named: Sized + 'static {
    /// What is chosen, for messages: `integration method`, `backend`.
    const WHAT: &'static str;
    /// Every name, in the order of the docs.
    const NAMES: &'static [&'static str];
    /// The name of this value.
    fn name(&self) -> &'static str;
    /// The value of a name of [`Named::NAMES`] (`None` for any other text).
    fn from_name(name: &str) -> Option<Self>;
}

/// A name that is none of the accepted ones.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what} {value:?}: must be one of {}", quoted(.expected))]
pub struct UnknownName {
    /// What was being chosen (`integration method`, `backend`).
    pub what: &'static str,
    /// The text given.
    pub value: String,
    /// The names accepted there.
    pub expected: &'static [&'static str],
}

/// `"a", "b", "c"`.
pub fn quoted(names: &[&str]) -> String {
    let names: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    names.join(", ")
}

/// The value of `text` among `accepted` (a subset of `T::NAMES`, in the order messages list
/// them).
pub fn parse_among<T: Named>(
    text: &str,
    accepted: &'static [&'static str],
) -> Result<T, UnknownName> {
    accepted
        .contains(&text)
        .then(|| T::from_name(text))
        .flatten()
        .ok_or_else(|| UnknownName {
            what: T::WHAT,
            value: text.to_string(),
            expected: accepted,
        })
}

/// [`std::str::FromStr`] of a [`Named`] type: any of its names.
pub fn parse<T: Named>(text: &str) -> Result<T, UnknownName> {
    parse_among(text, T::NAMES)
}

/// Serde: a string among `accepted`; any other string gives serde's own unknown-variant
/// message (`unknown variant `x`, expected one of …`), which the input errors turn into
/// `must be one of "a", "b"` (`crate::input`).
pub fn deserialize_among<'de, T: Named, D: serde::Deserializer<'de>>(
    d: D,
    accepted: &'static [&'static str],
) -> Result<T, D::Error> {
    struct Visit<T>(&'static [&'static str], std::marker::PhantomData<T>);
    impl<T: Named> serde::de::Visitor<'_> for Visit<T> {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "one of {}", quoted(self.0))
        }
        fn visit_str<E: serde::de::Error>(self, text: &str) -> Result<T, E> {
            parse_among(text, self.0).map_err(|_| E::unknown_variant(text, self.0))
        }
    }
    d.deserialize_str(Visit(accepted, std::marker::PhantomData))
}

/// `FromStr`, `Display` and serde `Deserialize` (every name accepted) of a [`Named`] type.
macro_rules! impl_named {
    ($t:ty) => {
        impl std::str::FromStr for $t {
            type Err = $crate::names::UnknownName;
            fn from_str(text: &str) -> Result<$t, $crate::names::UnknownName> {
                $crate::names::parse(text)
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::names::Named::name(self))
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<$t, D::Error> {
                $crate::names::deserialize_among(d, <$t as $crate::names::Named>::NAMES)
            }
        }
    };
}
pub(crate) use impl_named;

/// Which implementation of `J` and `f` runs: the emitted code, the numeric Newton-Euler, the IR
/// interpreter, or the emitted code when it exists (`auto`, simulations only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Backend {
    /// The emitted code of `generated/`; an error if absent or its model hash differs.
    Generated,
    /// The numeric Newton-Euler form (any model file).
    NewtonEuler,
    /// The IR interpreter on `generated/ir/<model>.json` (evaluation and checks only).
    Ir,
    /// Generated code when it exists and its model hash matches, else Newton-Euler with a notice
    /// (the default of simulations).
    #[default]
    Auto,
}

impl Backend {
    /// The backends that evaluate `J` and `f` themselves, in the order `eomgen check` tries them.
    pub const EVALUATORS: [Backend; 3] = [Backend::Generated, Backend::NewtonEuler, Backend::Ir];
    /// The names a simulation accepts (scenario files' `backend`, `--backend` of `simulate` and
    /// `linearize`), in the order of the docs.
    pub const SIMULATION_NAMES: &'static [&'static str] = &["generated", "newton-euler", "auto"];
    /// The names of [`Backend::EVALUATORS`] (`--backend` of `eval` and `compare`).
    pub const EVALUATOR_NAMES: &'static [&'static str] = &["generated", "newton-euler", "ir"];
}

impl Named for Backend {
    const WHAT: &'static str = "backend";
    const NAMES: &'static [&'static str] = &["generated", "newton-euler", "ir", "auto"];

    fn name(&self) -> &'static str {
        match self {
            Backend::Generated => "generated",
            Backend::NewtonEuler => "newton-euler",
            Backend::Ir => "ir",
            Backend::Auto => "auto",
        }
    }

    fn from_name(name: &str) -> Option<Backend> {
        Some(match name {
            "generated" => Backend::Generated,
            "newton-euler" => Backend::NewtonEuler,
            "ir" => Backend::Ir,
            "auto" => Backend::Auto,
            _ => return None,
        })
    }
}

impl_named!(Backend);

impl Backend {
    /// Serde of a scenario's `backend`: [`Backend::SIMULATION_NAMES`] only.
    pub fn deserialize_simulation<'de, D: serde::Deserializer<'de>>(
        d: D,
    ) -> Result<Backend, D::Error> {
        deserialize_among(d, Backend::SIMULATION_NAMES)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_reads_back_to_its_value() {
        for &name in Backend::NAMES {
            let b: Backend = name.parse().unwrap();
            assert_eq!(b.to_string(), name);
        }
        let e = "fast".parse::<Backend>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "backend \"fast\": must be one of \"generated\", \"newton-euler\", \"ir\", \"auto\""
        );
        assert!(parse_among::<Backend>("ir", Backend::SIMULATION_NAMES).is_err());
    }
}
