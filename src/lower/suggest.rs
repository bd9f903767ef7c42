//! "Did you mean" suggestions for misspelt names.

/// The candidate closest to `name`, if it is close enough to be a typo.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = match name.chars().count() {
        0..=2 => 1,
        3..=5 => 2,
        _ => 3,
    };
    candidates
        .into_iter()
        .filter(|c| *c != name && !c.is_empty())
        .map(|c| (strsim::damerau_levenshtein(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(b.1)))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::did_you_mean;

    #[test]
    fn close_names_are_suggested() {
        let names = ["sphere", "cylinder", "capsule", "box"];
        assert_eq!(did_you_mean("shpere", names), Some("sphere"));
        assert_eq!(did_you_mean("cylindre", names), Some("cylinder"));
        assert_eq!(did_you_mean("xyz", names), None);
        assert_eq!(did_you_mean("bx", names), Some("box"));
    }
}
