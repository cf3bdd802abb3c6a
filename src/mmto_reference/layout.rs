//! Where every named variable group sits in `x` (the order of the reference
//! solution's names, with the fixed initial state `s_0` last).

use super::params::{FIRST_CONTACT, N_INTERVALS};
use super::Variant;

/// One named group of variables, e.g. `s_3` (12 entries) or `dT_0` (1).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Group {
    /// Name as in `reference-solution.json` (`s_3`, `F0_9`, `Fbar1_soft`, …).
    pub name: String,
    /// Offset of the first entry in `x`.
    pub offset: usize,
    /// Number of entries.
    pub len: usize,
}

/// The variable layout of one variant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    groups: Vec<Group>,
    n: usize,
}

impl Layout {
    /// The layout of `variant`.
    pub fn new(variant: Variant) -> Self {
        let mut names: Vec<(String, usize)> = Vec::new();
        for n in 0..N_INTERVALS {
            names.push((format!("dT_{n}"), 1));
        }
        for n in 1..N_INTERVALS {
            names.push((format!("s_{n}"), 12));
        }
        names.push((format!("pose_{N_INTERVALS}"), 6));
        for n in 1..=N_INTERVALS {
            for k in 0..2 {
                names.push((format!("xe{k}_{n}"), 3));
                names.push((format!("ve{k}_{n}"), 3));
            }
        }
        for n in variant.first_force_knot()..=N_INTERVALS {
            for k in 0..2 {
                names.push((format!("F{k}_{n}"), 3));
                if variant == Variant::Aware {
                    names.push((format!("Fd{k}_{n}"), 1));
                }
            }
        }
        if variant == Variant::Aware {
            for n in FIRST_CONTACT..N_INTERVALS {
                for k in 0..2 {
                    names.push((format!("alpha{k}_{n}"), 1));
                }
            }
            for mode in ["soft", "stiff"] {
                for k in 0..2 {
                    names.push((format!("Fbar{k}_{mode}"), 1));
                }
            }
        }
        names.push(("s_0".to_owned(), 12));
        let mut offset = 0;
        let groups = names
            .into_iter()
            .map(|(name, len)| {
                let g = Group { name, offset, len };
                offset += len;
                g
            })
            .collect();
        Self { groups, n: offset }
    }

    /// All groups in order.
    pub fn groups(&self) -> &[Group] {
        &self.groups
    }

    /// Total number of entries (including the 12 fixed `s_0` entries).
    pub fn n(&self) -> usize {
        self.n
    }

    /// The group called `name`.
    pub fn group(&self, name: &str) -> Option<&Group> {
        self.groups.iter().find(|g| g.name == name)
    }

    /// Offset of group `name` (an internal name that must exist).
    pub(crate) fn offset(&self, name: &str) -> usize {
        self.group(name).map_or(usize::MAX, |g| g.offset)
    }

    /// Index of an entry named like `s_3[7]` or `dT_0[0]`.
    pub fn index_of(&self, entry: &str) -> Option<usize> {
        let (name, rest) = entry.split_once('[')?;
        let i: usize = rest.strip_suffix(']')?.parse().ok()?;
        let g = self.group(name)?;
        (i < g.len).then_some(g.offset + i)
    }

    /// Name of entry `index`, like `s_3[7]`.
    pub fn name_of(&self, index: usize) -> Option<String> {
        self.groups
            .iter()
            .find(|g| (g.offset..g.offset + g.len).contains(&index))
            .map(|g| format!("{}[{}]", g.name, index - g.offset))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_match_the_reference() {
        assert_eq!(Layout::new(Variant::Aware).n(), 378 + 12);
        assert_eq!(Layout::new(Variant::Agnostic).n(), 348 + 12);
    }

    #[test]
    fn names_round_trip() {
        let layout = Layout::new(Variant::Aware);
        for i in 0..layout.n() {
            let name = layout.name_of(i).unwrap_or_default();
            assert_eq!(layout.index_of(&name), Some(i), "{name}");
        }
        assert_eq!(layout.index_of("s_3[12]"), None);
        assert_eq!(layout.index_of("nonsense"), None);
    }
}
