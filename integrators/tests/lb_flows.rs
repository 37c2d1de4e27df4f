//! Validation of the LB fluid against analytic flows: slab Poiseuille (exact with TRT
//! Λ = 3/16), square-duct Poiseuille (series solution, second order), Taylor–Green decay
//! (second order), Couette (linear, exact).

use oif_core::Vec3;
use oif_integrators::lb::{Boundary, Collision, FluidParams, LbFluid, Real, Shape};

/// Runs until the largest change of the velocity field over `chunk` steps is below `tol`
/// times the largest speed; panics if that takes more than `max_steps`.
fn run_to_steady<T: Real>(fluid: &mut LbFluid<T>, chunk: usize, tol: f64, max_steps: usize) {
    let mut prev = fluid.velocity_field();
    let mut done = 0;
    loop {
        fluid.run(chunk).unwrap();
        done += chunk;
        let now = fluid.velocity_field();
        let umax = now
            .iter()
            .map(|u| u.iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        let change = now
            .iter()
            .zip(&prev)
            .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        if change <= tol * umax {
            return;
        }
        assert!(
            done < max_steps,
            "no steady state after {done} steps (change {change:e}, umax {umax:e})"
        );
        prev = now;
    }
}

struct Slab {
    h: f64,
    wall_low: f64,
    peak: f64,
    coeff: f64,
}

/// Slab channel of `n` fluid layers across y, walls halfway below layer 0 and above layer n-1,
/// in physical units with agrid 0.5, driven along x.
fn slab<T: Real>(n: usize, nu: f64, collision: Collision) -> (LbFluid<T>, Slab) {
    let a = 0.5;
    let tau = 0.1;
    let rho = 1.2;
    let f = 2e-3;
    let params = FluidParams::new([3, n + 2, 1], a, tau, rho, nu)
        .with_body_force_density(Vec3::new(f, 0.0, 0.0))
        .with_collision(collision)
        .with_boundary(Boundary::fixed(Shape::slab(1, a, (n as f64 + 1.0) * a)));
    let h = n as f64 * a;
    let coeff = f / (2.0 * rho * nu);
    (
        LbFluid::new(params).unwrap(),
        Slab {
            h,
            wall_low: a,
            peak: f * h * h / (8.0 * rho * nu),
            coeff,
        },
    )
}

fn slab_error<T: Real>(fluid: &LbFluid<T>, s: &Slab) -> (f64, f64) {
    let profile = fluid.velocity_profile(1, 0);
    assert_eq!(profile.len(), (s.h / 0.5).round() as usize, "fluid layers");
    let mut err = 0.0f64;
    let mut peak = 0.0f64;
    for p in &profile {
        let y = p.position - s.wall_low;
        let exact = s.coeff * y * (s.h - y);
        err = err.max((p.value - exact).abs());
        peak = peak.max(p.value);
    }
    (err / s.peak, peak)
}

#[test]
fn slab_poiseuille_trt_magic_is_exact_to_round_off() {
    // two viscosities: with Λ = 3/16 the wall sits mid-link whatever tau+ is
    for nu in [0.5, 4.0] {
        let (mut fluid, s) = slab::<f64>(9, nu, Collision::default());
        let tp = fluid.rates().tau_plus;
        run_to_steady(&mut fluid, 200, 1e-15, 200_000);
        let (err, peak) = slab_error(&fluid, &s);
        assert!(
            err < 1e-11,
            "nu = {nu} (tau+ = {tp}): max error {err:e} of peak"
        );
        // odd number of layers: the middle node sits on the centre line, where u = f H^2/(8 rho nu)
        assert!(
            ((peak - s.peak) / s.peak).abs() < 1e-11,
            "peak {peak} vs {}",
            s.peak
        );
    }
}

#[test]
fn slab_poiseuille_bgk_shows_the_viscosity_dependent_slip() {
    // the same flow with BGK at tau = 5.3: the wall moves off mid-link, O(1e-2) error. This is
    // what the exactness test above would catch if the magic parameter were not honoured.
    let (mut fluid, s) = slab::<f64>(9, 4.0, Collision::Bgk);
    run_to_steady(&mut fluid, 200, 1e-12, 200_000);
    let (err, _) = slab_error(&fluid, &s);
    assert!(err > 1e-3, "BGK error {err:e} unexpectedly small");
}

#[test]
fn slab_poiseuille_in_f32_storage() {
    let (mut fluid, s) = slab::<f32>(9, 0.5, Collision::default());
    run_to_steady(&mut fluid, 200, 1e-6, 100_000);
    fluid.run(2000).unwrap();
    let (err, _) = slab_error(&fluid, &s);
    eprintln!("f32 slab Poiseuille: max error {err:e} of the peak");
    // NOTE: rounding the populations (~w_q rho) to f32 each step leaves a ~1e-4 relative
    // error at this small lattice speed (1.7e-3); f64 storage is exact to 1e-11 above.
    assert!(err < 1e-3, "f32 error {err:e}");
}

/// Series solution of the square duct $(0, L)^2$ for $u_z$ driven by force density $f$.
fn duct_exact(y: f64, z: f64, l: f64, f: f64, mu: f64) -> f64 {
    // u = 16 a^2 f / (mu pi^3) sum_{n odd} (-1)^((n-1)/2) [1 - cosh(n pi Z/2a)/cosh(n pi/2)]
    //     cos(n pi Y / 2a) / n^3 with a = L/2 and Y, Z measured from the centre
    let a = 0.5 * l;
    let (yy, zz) = (y - a, z - a);
    let pi = std::f64::consts::PI;
    let mut s = 0.0;
    let mut n = 1;
    while n < 200 {
        let nf = n as f64;
        let sign = if (n / 2) % 2 == 0 { 1.0 } else { -1.0 };
        let ratio = (nf * pi * zz / (2.0 * a)).cosh() / (nf * pi / 2.0).cosh();
        s += sign * (1.0 - ratio) * (nf * pi * yy / (2.0 * a)).cos() / nf.powi(3);
        n += 2;
    }
    16.0 * a * a * f / (mu * pi.powi(3)) * s
}

/// Relative L2 error of the duct flow with `n` fluid nodes across (diffusive scaling: tau+
/// and the lattice peak speed fixed).
fn duct_error(n: usize) -> f64 {
    let a = 1.0 / n as f64; // duct side 1
    let tau = a * a; // nu_lb = nu tau / a^2 fixed
    let nu = 0.1;
    let rho = 1.0;
    let f = 0.5; // peak u ~ 0.07 f L^2/(mu) ~ 0.35 physical, 0.35/n lattice... fixed Ma * n
    let params = FluidParams::new([n + 2, n + 2, 1], a, tau, rho, nu)
        .with_body_force_density(Vec3::new(0.0, 0.0, f))
        .with_boundary(Boundary::fixed(Shape::Union(vec![
            Shape::slab(0, a, (n as f64 + 1.0) * a),
            Shape::slab(1, a, (n as f64 + 1.0) * a),
        ])));
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    // start from the analytic field: the steady state is unique, this only shortens the way
    fluid.initialize_with(|x| {
        (
            rho,
            Vec3::new(0.0, 0.0, duct_exact(x[0] - a, x[1] - a, 1.0, f, rho * nu)),
        )
    });
    run_to_steady(&mut fluid, 500, 1e-10, 400_000);
    let (mut num, mut den) = (0.0, 0.0);
    for j in 1..=n {
        for i in 1..=n {
            let idx = fluid.node_index([i, j, 0]);
            let x = fluid.node_position([i, j, 0]);
            let exact = duct_exact(x[0] - a, x[1] - a, 1.0, f, rho * nu);
            let u = fluid.node_velocity(idx)[2];
            num += (u - exact).powi(2);
            den += exact * exact;
        }
    }
    (num / den).sqrt()
}

#[test]
fn square_duct_poiseuille_converges_at_second_order() {
    let ns = [8, 16, 32];
    let errs: Vec<f64> = ns.iter().map(|&n| duct_error(n)).collect();
    let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("square duct: N = {ns:?}, L2 errors = {errs:?}, orders = {orders:?}");
    assert!(errs[0] < 0.05, "N = 8 error {}", errs[0]);
    for o in &orders {
        assert!(*o > 1.8, "convergence order {o:.3} (errors {errs:?})");
    }
}

/// Measured decay rate of the Taylor–Green vortex velocity amplitude on an n x n periodic box
/// over the first lifetime, relative to 2 nu k^2 (diffusive scaling).
fn taylor_green_rate_error(n: usize, collision: Collision) -> f64 {
    let a = 1.0 / n as f64;
    let tau = a * a;
    let nu = 0.1; // nu_lb = 0.1, tau+ = 0.8
    let u0 = 0.32; // lattice amplitude 0.32 a/tau... = 0.32/n: 0.01 at n = 32
    let k = 2.0 * std::f64::consts::PI; // box side 1
    let params = FluidParams::new([n, n, 1], a, tau, 1.0, nu).with_collision(collision);
    let mut fluid = LbFluid::<f64>::new(params).unwrap();
    let mode = |x: &Vec3| {
        Vec3::new(
            -(k * x[0]).cos() * (k * x[1]).sin(),
            (k * x[0]).sin() * (k * x[1]).cos(),
            0.0,
        )
    };
    fluid.initialize_with(|x| (1.0, mode(x) * u0));
    let amplitude = |fl: &LbFluid<f64>| {
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..n {
            for i in 0..n {
                let idx = fl.node_index([i, j, 0]);
                let m = mode(&fl.node_position([i, j, 0]));
                num += fl.node_velocity(idx).dot(&m);
                den += m.dot(&m);
            }
        }
        num / den
    };
    let rate = 2.0 * nu * k * k; // physical, amplitude ~ exp(-rate t)
    let lifetime_steps = (1.0 / rate / tau).round() as usize;
    let t1 = lifetime_steps / 10;
    fluid.run(t1).unwrap();
    let a1 = amplitude(&fluid);
    fluid.run(lifetime_steps - t1).unwrap();
    let a2 = amplitude(&fluid);
    let measured = (a1 / a2).ln() / ((lifetime_steps - t1) as f64 * tau);
    measured / rate - 1.0
}

#[test]
fn taylor_green_decay_within_one_percent_and_second_order() {
    let ns = [16, 32, 64];
    let errs: Vec<f64> = ns
        .iter()
        .map(|&n| taylor_green_rate_error(n, Collision::default()))
        .collect();
    let orders: Vec<f64> = errs
        .windows(2)
        .map(|w| (w[0] / w[1]).abs().log2())
        .collect();
    eprintln!("Taylor-Green: N = {ns:?}, relative rate errors = {errs:?}, orders = {orders:?}");
    assert!(errs[1].abs() < 0.01, "N = 32 rate error {:.3e}", errs[1]);
    for o in &orders {
        assert!(*o > 1.8, "order {o:.3} (errors {errs:?})");
    }
}

#[test]
fn couette_profile_is_linear_for_trt_and_bgk() {
    for collision in [Collision::default(), Collision::Bgk] {
        let a = 1.0;
        let n = 10;
        let u_wall = 0.05;
        let params = FluidParams::new([4, n + 2, 1], a, 1.0, 1.0, 0.3)
            .with_collision(collision)
            .with_boundary(Boundary::fixed(Shape::HalfSpace {
                normal: Vec3::new(0.0, 1.0, 0.0),
                offset: a,
            }))
            .with_boundary(Boundary::moving(
                Shape::HalfSpace {
                    normal: Vec3::new(0.0, -1.0, 0.0),
                    offset: -(n as f64 + 1.0) * a,
                },
                Vec3::new(u_wall, 0.0, 0.0),
            ));
        let mut fluid = LbFluid::<f64>::new(params).unwrap();
        run_to_steady(&mut fluid, 200, 1e-14, 200_000);
        let profile = fluid.velocity_profile(1, 0);
        assert_eq!(profile.len(), n);
        for p in &profile {
            let exact = u_wall * (p.position - a) / (n as f64 * a);
            assert!(
                (p.value - exact).abs() < 1e-11 * u_wall,
                "{}: y = {}: {} vs {exact}",
                collision.name(),
                p.position,
                p.value
            );
        }
        // the transverse velocity vanishes
        assert!(
            fluid
                .velocity_profile(1, 1)
                .iter()
                .all(|p| p.value.abs() < 1e-13)
        );
    }
}
