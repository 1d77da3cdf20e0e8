//! Results do not depend on the number of threads: every parallel loop
//! writes disjoint outputs in a fixed order and reductions are sequential,
//! so 1- and 2-thread runs of a Kalthoff-type scene are bit-identical.

use cpm::time::Explicit;

fn run(threads: usize) -> (Vec<[f64; 2]>, f64) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/kalthoff_winkler_elastic.toml"
    ))
    .unwrap()
    .replace("spacing = 1.0e-3", "spacing = 2.0e-3");
    let p = cpm::problem::parse(&text, "kalthoff").unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (model, info) = cpm::scene::build(&p, false).unwrap();
        let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
        for _ in 0..60 {
            s.step().unwrap();
        }
        (s.state.u.clone(), s.state.energies.internal)
    })
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let (u1, e1) = run(1);
    let (u2, e2) = run(2);
    assert_eq!(e1.to_bits(), e2.to_bits());
    assert!(u1
        .iter()
        .zip(&u2)
        .all(|(a, b)| a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits()));
    assert!(u1.iter().any(|u| u[0] != 0.0), "the scene moved");
}
