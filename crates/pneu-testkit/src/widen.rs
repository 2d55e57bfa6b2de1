//! The f64 copy of an f32 config, for tests that compare a law in f32
//! with the same law in f64 at the same (rounded) parameters.

/// `widen!(c => OrificeConfig { a_e, c_q })` is
/// `OrificeConfig { a_e: c.a_e as f64, c_q: c.c_q as f64 }`; fields that
/// are not plain floats follow in `with { field: value }`.
#[macro_export]
macro_rules! widen {
    ($c:expr => $ty:ident { $($field:ident),* $(,)? }
        $(with { $($other:ident: $value:expr),* $(,)? })?) => {
        $ty {
            $($field: $c.$field as f64,)*
            $($($other: $value,)*)?
        }
    };
}

#[cfg(test)]
mod tests {
    #[derive(Debug, PartialEq)]
    struct Pair<T> {
        a: T,
        b: T,
        tag: u8,
    }

    #[test]
    fn widen_copies_every_named_field() {
        let c = Pair {
            a: 0.1f32,
            b: -2.5f32,
            tag: 3,
        };
        let w = widen!(c => Pair { a, b } with { tag: c.tag });
        assert_eq!(
            w,
            Pair {
                a: 0.1f32 as f64,
                b: -2.5,
                tag: 3
            }
        );
    }
}
