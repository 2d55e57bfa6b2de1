use super::*;

#[test]
fn splitmix64_matches_the_reference_stream() {
    // Reference outputs of SplitMix64 from seed 0 (Vigna's splitmix64.c).
    let mut r = SplitMix64(0);
    assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
    assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
}

#[test]
fn floats_are_in_their_ranges() {
    let mut s = SplitMix64(1);
    let mut x = XorShift64Star(0x9E37_79B9_7F4A_7C15);
    let mut m = XorShift64(7);
    let mut l = Lcg64::mmix(11);
    for _ in 0..10_000 {
        assert!((0.0..1.0).contains(&s.next_f64()));
        assert!((-1.0..1.0).contains(&s.next_signed()));
        assert!((0.0..1.0).contains(&x.next_f64()));
        assert!(x.next_gauss4().abs() <= 2.0 * 3f64.sqrt());
        assert!((-0.5..0.5).contains(&m.next_centred()));
        assert!((0.0..1.0).contains(&l.next_f64()));
    }
    let w = Lcg64::plus_one(3).walk(1000, 0.0, 70.0, 6.0);
    assert!(w.iter().all(|x| (0.0..=70.0).contains(x)));
}

#[test]
fn the_same_seed_gives_the_same_stream() {
    let a: Vec<u64> = (0..8)
        .scan(Lcg64::mmix(5), |g, _| Some(g.next_u64()))
        .collect();
    let b: Vec<u64> = (0..8)
        .scan(Lcg64::mmix(5), |g, _| Some(g.next_u64()))
        .collect();
    assert_eq!(a, b);
}
