//! Prints the cone sets and sector layouts (the tables shaders receive),
//! or with `--ring-angles` the solved ring angles of every layout, in the
//! form of `hemisphere::cones::LAYOUTS`' third column (to update that table
//! after a layout change; `tabulated_ring_angles_are_the_solved_ones`
//! checks it).
//!
//!     cargo run --release --example cone_sets [-- K N]
//!     cargo run --release --example cone_sets -- --ring-angles

use dirocc::hemisphere::cones::LAYOUTS;
use dirocc::hemisphere::{ConeSet, SectorLayout};

fn print_ring_angles() {
    for (k, rings, _) in LAYOUTS {
        let t: Vec<String> =
            ConeSet::solve_ring_angles(rings).iter().map(|t| format!("{:.4}", t.to_degrees())).collect();
        println!("K = {k:>2}, rings {rings:?}: &[{}]", t.join(", "));
    }
}

fn main() {
    if std::env::args().any(|a| a == "--ring-angles") {
        return print_ring_angles();
    }
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (k, n) = (args.first().copied().unwrap_or(15), args.get(1).copied().unwrap_or(5));
    let t0 = std::time::Instant::now();
    let cones = ConeSet::new(k).unwrap_or_else(|e| panic!("{e}"));
    let solve_ms = t0.elapsed().as_secs_f64() * 1e3;
    let sectors = SectorLayout::new(&cones, n).unwrap_or_else(|e| panic!("{e}"));
    println!("K = {k} cones (built in {solve_ms:.0} ms), N = {n} sectors");
    println!(
        "{:>4} {:>8} {:>8} {:>10} {:>10} {:>10} {:>7}",
        "cone", "θ deg", "φ deg", "half deg", "weight", "Ω sr", "sector"
    );
    for j in 0..k {
        let a = cones.axes[j];
        println!(
            "{j:>4} {:>8.2} {:>8.2} {:>10.2} {:>10.5} {:>10.5} {:>7}",
            a.z.acos().to_degrees(),
            a.y.atan2(a.x).to_degrees(),
            cones.half_angles[j].to_degrees(),
            cones.weights[j],
            cones.solid_angles[j],
            sectors.sector_of_cone[j]
        );
    }
    let w: f64 = cones.weights.iter().sum();
    let o: f64 = cones.solid_angles.iter().sum();
    let spread = cones.solid_angles.iter().map(|x| x / (o / k as f64) - 1.0).fold(0.0f64, |m, d| m.max(d.abs()));
    println!(
        "Σw = {w:.6} (π = {:.6}), ΣΩ = {o:.6}, largest cell-size deviation {:.2}%",
        std::f64::consts::PI,
        100.0 * spread
    );
}
