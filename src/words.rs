//! Lists of allowed values in error messages, written one way everywhere:
//! `a, b or c` (and `"a", "b" or "c"` for quoted names).

use strum::VariantArray;

/// `a, b or c`; one item alone; empty for none.
pub fn or_list<S: AsRef<str>>(items: &[S]) -> String {
    match items.split_last() {
        Some((last, [])) => last.as_ref().to_string(),
        Some((last, rest)) => {
            let rest: Vec<&str> = rest.iter().map(AsRef::as_ref).collect();
            format!("{} or {}", rest.join(", "), last.as_ref())
        }
        None => String::new(),
    }
}

/// The names of an enum's variants as its strum derive spells them, quoted:
/// `"a", "b" or "c"`.
pub fn quoted_variants<T: VariantArray + Copy + Into<&'static str>>() -> String {
    let names: Vec<String> = T::VARIANTS
        .iter()
        .map(|&v| format!("\"{}\"", v.into()))
        .collect();
    or_list(&names)
}

#[cfg(test)]
mod tests {
    use super::or_list;

    #[test]
    fn lists_read_as_words() {
        assert_eq!(or_list::<&str>(&[]), "");
        assert_eq!(or_list(&["a"]), "a");
        assert_eq!(or_list(&["a", "b"]), "a or b");
        assert_eq!(or_list(&["a", "b", "c"]), "a, b or c");
    }
}
