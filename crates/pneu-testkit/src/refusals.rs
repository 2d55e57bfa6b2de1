//! Table-driven checks of config validation: one valid config, many
//! single edits, each with the error it must give.

/// For every row `edit => expected, ...;`: a fresh copy `let mut c = ok;`,
/// the edit (an assignment to the copy), then `check(c, expected, ...)`.
/// The copy is named by the caller:
/// `refusals! { ok, |c| err_at; c.mass = -2.0 => "mass", ErrorKind::NotPositive; }`.
#[macro_export]
macro_rules! refusals {
    ($ok:expr, |$c:ident| $check:expr; $($edit:expr => $($expect:expr),+;)*) => {
        $({
            let mut $c = $ok;
            $edit;
            $check($c, $($expect),+);
        })*
    };
}

#[cfg(test)]
mod tests {
    #[derive(Debug, Clone, Copy)]
    struct Config {
        a: f64,
        b: [f64; 2],
    }

    #[test]
    fn each_row_edits_a_fresh_copy() {
        let ok = Config {
            a: 1.0,
            b: [2.0, 3.0],
        };
        let mut seen = std::vec::Vec::new();
        let mut check = |c: Config, tag: &str| seen.push((c.a, c.b, tag.to_owned()));
        refusals! { ok, |c| check;
            c.a = -1.0 => "a";
            c.b[1] = 0.0 => "b";
        }
        assert_eq!(
            seen,
            [
                (-1.0, [2.0, 3.0], "a".to_owned()),
                (1.0, [2.0, 0.0], "b".to_owned())
            ]
        );
    }
}
