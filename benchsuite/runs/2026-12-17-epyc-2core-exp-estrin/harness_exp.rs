use std::time::Instant;
fn main() {
    let isa = soft_planner::Isa::detect();
    let n = 810_000 * 9;
    let base: Vec<f64> = (0..n).map(|i| -((i % 977) as f64) * 0.013).collect();
    let mut x = vec![0.0; 4096];
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t = Instant::now();
        for c in base.chunks(4096) {
            let b = &mut x[..c.len()];
            b.copy_from_slice(c);
            isa.exp_nonpositive_in_place(b);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let s: f64 = x.iter().sum();
    println!("{isa:?} exp of {n} values: best {:.4} s ({:.2} ns/value) sum {s}", best, best / n as f64 * 1e9);
}
