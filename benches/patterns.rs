//! How well a sample pattern measures a pixel's coverage by an edge: the
//! RMS error of the fraction of a pattern's points inside random half-planes
//! that cross the unit square, against the exact area, for the renderer's
//! pattern (`render::sampling::Pattern`, regular and shifted at random),
//! for the rank-1 lattice it is made of except at the searched counts (2 x 2
//! to 4 x 4), and for the `m x m` grid of strata it replaced (stratum
//! centres, and one uniform point per stratum). Two sets of edges: every angle, and within 6
//! degrees of an axis (floors, horizons, boxes, checkerboards).
//!
//! Run: `cargo bench --bench patterns` (200,000 edges per set; the jittered
//! patterns are drawn afresh for each edge). The table is quoted in
//! `docs/performance.md`, "Sampling patterns". Without `--bench` (as `cargo
//! test --all-targets` runs it) it measures 4,000 edges and checks that the
//! pattern beats the grid on edges near an axis, and that the searched
//! patterns beat the lattice at every angle without losing near the axes.

use scenetool::render::sampling::{self, Pattern, Rng};

/// A half-plane `n . p < c` crossing the unit square, and its area inside.
struct Edge {
    normal: (f64, f64),
    offset: f64,
    area: f64,
}

/// `count` edges: the normal's angle uniform (or within `spread` radians of
/// an axis), the offset uniform over the square's projection on the normal.
fn edges(count: usize, near_axis: Option<f64>, rng: &mut Rng) -> Vec<Edge> {
    (0..count)
        .map(|_| {
            let angle = match near_axis {
                None => std::f64::consts::TAU * rng.next_f64(),
                Some(spread) => {
                    let axis = (rng.next_u64() % 4) as f64 * std::f64::consts::FRAC_PI_2;
                    axis + spread * (2.0 * rng.next_f64() - 1.0)
                }
            };
            let normal = (angle.cos(), angle.sin());
            let lo = normal.0.min(0.0) + normal.1.min(0.0);
            let hi = normal.0.max(0.0) + normal.1.max(0.0);
            let offset = lo + (hi - lo) * rng.next_f64();
            Edge { normal, offset, area: clipped_area(normal, offset) }
        })
        .collect()
}

/// The area of `{p in [0, 1]² : n . p < c}` (the square clipped by the
/// half-plane, by the shoelace formula).
fn clipped_area(n: (f64, f64), c: f64) -> f64 {
    let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    let side = |p: (f64, f64)| n.0 * p.0 + n.1 * p.1 - c;
    let mut polygon = Vec::with_capacity(5);
    for (i, &p) in corners.iter().enumerate() {
        let q = corners[(i + 1) % 4];
        let (fp, fq) = (side(p), side(q));
        if fp <= 0.0 {
            polygon.push(p);
        }
        if (fp < 0.0) != (fq < 0.0) {
            let t = fp / (fp - fq);
            polygon.push((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
        }
    }
    let twice: f64 = (0..polygon.len())
        .map(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    twice.abs() / 2.0
}

/// The patterns compared, each of `m²` points.
#[derive(Clone, Copy)]
enum Candidate {
    GridCentres,
    GridJittered,
    Renderer,
    RendererShifted,
    Lattice,
    LatticeShifted,
}

impl Candidate {
    const ALL: [Candidate; 6] = [
        Candidate::GridCentres,
        Candidate::Renderer,
        Candidate::Lattice,
        Candidate::GridJittered,
        Candidate::RendererShifted,
        Candidate::LatticeShifted,
    ];

    fn name(self) -> &'static str {
        match self {
            Candidate::GridCentres => "grid, centres",
            Candidate::Renderer => "pattern",
            Candidate::Lattice => "lattice",
            Candidate::GridJittered => "grid, jittered",
            Candidate::RendererShifted => "pattern, shifted",
            Candidate::LatticeShifted => "lattice, shifted",
        }
    }

    fn points(self, m: u32, rng: &mut Rng) -> Vec<(f64, f64)> {
        let grid = |jitter: bool, rng: &mut Rng| -> Vec<(f64, f64)> {
            let mut points = Vec::with_capacity((m * m) as usize);
            for b in 0..m {
                for a in 0..m {
                    let (da, db) = if jitter { (rng.next_f64(), rng.next_f64()) } else { (0.5, 0.5) };
                    points.push(((a as f64 + da) / m as f64, (b as f64 + db) / m as f64));
                }
            }
            points
        };
        let pattern = match self {
            Candidate::Lattice | Candidate::LatticeShifted => Pattern::lattice(m * m),
            _ => Pattern::new(m * m),
        };
        match self {
            Candidate::GridCentres => grid(false, rng),
            Candidate::GridJittered => grid(true, rng),
            Candidate::Renderer | Candidate::Lattice => pattern.points((0.0, 0.0)).collect(),
            Candidate::RendererShifted | Candidate::LatticeShifted => {
                pattern.points(sampling::shift(true, rng)).collect()
            }
        }
    }

    fn random(self) -> bool {
        matches!(self, Candidate::GridJittered | Candidate::RendererShifted | Candidate::LatticeShifted)
    }
}

/// RMS coverage error of `pattern` with `m²` points over `edges`.
fn rms_error(pattern: Candidate, m: u32, edges: &[Edge], rng: &mut Rng) -> f64 {
    let fixed = (!pattern.random()).then(|| pattern.points(m, rng));
    let squares: f64 = edges
        .iter()
        .map(|e| {
            let drawn;
            let points = match &fixed {
                Some(p) => p,
                None => {
                    drawn = pattern.points(m, rng);
                    &drawn
                }
            };
            let inside = points.iter().filter(|p| e.normal.0 * p.0 + e.normal.1 * p.1 < e.offset).count();
            (inside as f64 / points.len() as f64 - e.area).powi(2)
        })
        .sum();
    (squares / edges.len() as f64).sqrt()
}

fn main() {
    let bench = std::env::args().any(|a| a == "--bench");
    let count = if bench { 200_000 } else { 4_000 };
    let mut rng = Rng::new(2026, 12, 14);
    let all = edges(count, None, &mut rng);
    let axial = edges(count, Some(6f64.to_radians()), &mut rng);
    let sizes: &[u32] = if bench { &[2, 3, 4, 5, 8, 16] } else { &[2, 3, 4, 8] };
    println!("RMS coverage error over {count} random edges: every angle / within 6 degrees of an axis\n");
    print!("| samples |");
    for p in Candidate::ALL {
        print!(" {} |", p.name());
    }
    println!("\n|---|{}", "---|".repeat(Candidate::ALL.len()));
    let mut failures = Vec::new();
    for &m in sizes {
        print!("| {m} x {m} |");
        let mut errors = Vec::new();
        for p in Candidate::ALL {
            let (a, b) = (rms_error(p, m, &all, &mut rng), rms_error(p, m, &axial, &mut rng));
            errors.push((a, b));
            print!(" {a:.4} / {b:.4} |");
        }
        println!();
        // The reason for one point per row and column: near an axis it
        // resolves N steps, the grid m (in `ALL` order: regular grid 0,
        // pattern 1; jittered grid 3, shifted pattern 4).
        if errors[1].1 >= 0.6 * errors[0].1 || errors[4].1 >= errors[3].1 {
            failures.push(format!("the pattern does not beat the grid near the axes at {m} x {m}"));
        }
        // The reason for the searched rows (`sampling::SEARCHED`): less
        // error than the lattice (2) at every angle, as much near the axes.
        let searched = Pattern::new(m * m) != Pattern::lattice(m * m);
        if searched && (errors[1].0 > 0.95 * errors[2].0 || errors[1].1 > 1.03 * errors[2].1) {
            failures.push(format!("the searched pattern does not beat the lattice at {m} x {m}"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
