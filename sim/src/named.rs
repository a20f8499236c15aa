//! Settings chosen by name: on the command line, in a run's `config.json` and from Python.

/// A setting with a fixed set of values, each with one name.
pub trait Named: Copy + Eq + 'static {
    /// What the setting is, as error messages name it ("physics model").
    const WHAT: &'static str;
    /// Every value, in the order the help lists them.
    const VALUES: &'static [Self];

    /// Other names a value is also read by (an earlier name, which older run folders hold); never
    /// written.
    const ALIASES: &'static [(&'static str, Self)] = &[];

    /// The value's name.
    fn name(self) -> &'static str;

    /// The value called `name` (or one of [`Named::ALIASES`]), or a line that names the setting and lists
    /// its names.
    fn from_name(name: &str) -> Result<Self, String> {
        let alias = Self::ALIASES.iter().find(|(a, _)| *a == name).map(|&(_, v)| v);
        Self::VALUES.iter().copied().find(|v| v.name() == name).or(alias).ok_or_else(|| {
            let names: Vec<_> = Self::VALUES.iter().map(|v| v.name()).collect();
            format!("unknown {} '{name}' (expected one of: {})", Self::WHAT, names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ContactSolve, PhysicsModel, TaskKind};

    fn round_trips<T: Named + std::fmt::Debug>() {
        for &value in T::VALUES {
            assert_eq!(T::from_name(value.name()), Ok(value));
        }
    }

    #[test]
    fn every_name_parses_back_and_others_are_listed() {
        round_trips::<TaskKind>();
        round_trips::<PhysicsModel>();
        round_trips::<ContactSolve>();
        assert_eq!(
            PhysicsModel::from_name("wheels"),
            Err("unknown physics model 'wheels' (expected one of: arm, single-body)".to_string())
        );
        assert_eq!(PhysicsModel::from_name("gripper"), Ok(PhysicsModel::SingleBody), "the earlier name still reads");
    }
}
