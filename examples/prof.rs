use latentbn::gplvm::pca_init;
use latentbn::gplvm::psi::{PsiInputs, psi_backward, psi_stats};
use rand::{SeedableRng, rngs::StdRng};
use std::time::Instant;
fn main() {
    let t = latentbn::table::read_numeric(std::path::Path::new("../shared/data/oil/DataTrn.txt"))
        .unwrap();
    let mut rng = StdRng::seed_from_u64(0);
    let p = pca_init(t.values.as_ref(), 10, 30, &mut rng);
    let inp = PsiInputs {
        mean: p.x_mean.as_ref(),
        var: p.x_var.as_ref(),
        z: p.z.as_ref(),
        kernel_variance: 1.0,
        lengthscales: &p.lengthscales,
    };
    let lp = latentbn::gplvm::psi::log_psi1(&inp);
    let mut h = [0usize; 6];
    for i in 0..1000 {
        for j in 0..30 {
            let v = lp[(i, j)];
            let b = if v > 0.0 {
                0
            } else if v > -10.0 {
                1
            } else if v > -100.0 {
                2
            } else if v > -700.0 {
                3
            } else if v > -1e5 {
                4
            } else {
                5
            };
            h[b] += 1;
        }
    }
    println!("{:?} ell {:?}", h, p.lengthscales);
    let t0 = Instant::now();
    let mut acc = 0.0;
    for i in 0..465000 {
        acc += (-(i as f64) * 1e-4).exp();
    }
    println!("465k exps {:?} {acc}", t0.elapsed());
    for _ in 0..3 {
        let t0 = Instant::now();
        let st = psi_stats(&inp);
        let t1 = t0.elapsed();
        let d1 = faer::Mat::<f64>::zeros(1000, 30);
        let d2 = faer::Mat::<f64>::from_fn(30, 30, |_, _| 1.0);
        let t2 = Instant::now();
        let mut st = st;
        let _g = psi_backward(&inp, &mut st, 0.1, d1.as_ref(), d2.as_ref());
        println!("fwd {:?} bwd {:?}", t1, t2.elapsed());
    }
}
#[allow(dead_code)]
fn hist() {}
