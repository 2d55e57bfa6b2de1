//! Shared by the controller benchmarks: a Criterion benchmark that feeds a
//! controller's tick the next of a cycled set of recorded inputs, and the
//! `main` of a benchmark of one controller's entry points.

use criterion::Criterion;

/// Benchmarks `tick` as `id`: iteration `n` hands it the input at
/// `n mod inputs.len()` (a mask: the length must be a power of two, so the
/// index costs no division) and that index; what `tick` returns goes to
/// Criterion's black box.
pub fn cycled<I, R>(
    c: &mut Criterion,
    id: &str,
    inputs: &[I],
    mut tick: impl FnMut(usize, &I) -> R,
) {
    assert!(
        inputs.len().is_power_of_two(),
        "cycled: inputs.len() = {} is not a power of two",
        inputs.len()
    );
    let mask = inputs.len() - 1;
    let mut n = 0usize;
    c.bench_function(id, |b| {
        b.iter(|| {
            let k = n & mask;
            n += 1;
            tick(k, &inputs[k])
        })
    });
}

/// The `main` of a benchmark of one controller: `$full::<f64>` (the full
/// `update`), then `$commands` (the commands-only `update_commands`, f64),
/// then `$full::<f32>`; `$full` takes the precision's name.
macro_rules! full_and_commands_main {
    ($full:ident, $commands:ident) => {
        fn full_and_commands(c: &mut criterion::Criterion) {
            $full::<f64>(c, "f64");
            $commands(c);
            $full::<f32>(c, "f32");
        }
        criterion::criterion_group!(benches, full_and_commands);
        criterion::criterion_main!(benches);
    };
}
pub(crate) use full_and_commands_main;
