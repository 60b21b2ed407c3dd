//! The stage choices a scene spells by name (the stabilization rule and
//! the consolidation scheme): their names, their errors, and how manifests
//! store them.

pub(super) fn is_serial(s: &shake_sim::consolidate::Scheme) -> bool {
    *s == shake_sim::consolidate::Scheme::Serial
}

pub(super) fn queue() -> shake_sim::StabilizationRule {
    shake_sim::StabilizationRule::Queue
}

/// A stage choice that scenes and manifests spell by name: the
/// stabilization rule and the consolidation scheme.
pub(super) trait Named: Copy + 'static {
    /// The stage key it is given by.
    const KEY: &'static str;
    /// Every choice, in the order the errors list them.
    const ALL: &'static [Self];
    /// The choice's name, as scenes spell it.
    fn name(self) -> &'static str;
}

impl Named for shake_sim::StabilizationRule {
    const KEY: &'static str = "stabilization";
    const ALL: &'static [Self] = &[Self::Passes, Self::Queue];
    fn name(self) -> &'static str {
        self.name()
    }
}

impl Named for shake_sim::consolidate::Scheme {
    const KEY: &'static str = "mc";
    const ALL: &'static [Self] = &[Self::Serial, Self::Checkerboard, Self::Floored];
    fn name(self) -> &'static str {
        self.name()
    }
}

/// The choice of that name.
pub(super) fn by_name<T: Named>(name: &str) -> Option<T> {
    T::ALL.iter().copied().find(|c| c.name() == name)
}

/// The error of a name that is none of the choices, for `key`.
pub(super) fn not_a_choice<T: Named>(key: &str, name: &str) -> String {
    let names: Vec<String> = T::ALL.iter().map(|c| format!("{:?}", c.name())).collect();
    format!("{key} = {name:?}: must be {}", names.join(" or "))
}

/// A [`Named`] choice in manifests, by its name.
pub(super) mod named {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<T: super::Named, S: Serializer>(c: &T, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(c.name())
    }

    pub fn deserialize<'de, T: super::Named, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
        let name = String::deserialize(d)?;
        super::by_name(&name)
            .ok_or_else(|| serde::de::Error::custom(super::not_a_choice::<T>(T::KEY, &name)))
    }
}
