//! Benchmarks of the hot functions (`cargo bench`): the tyre, the PMSM, the practical EMS
//! algorithm, the discrete outer loop and one full simulation step of the Table A1 vehicle.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use evsim_ems::inner::{Distribution, Drive, FluxRule, RatioRule, WheelInput, distribute_into};
use evsim_ems::outer::{OuterGains, OuterLoop};
use evsim_sim::{Scenario, Simulation};
use evsim_tyre::{ContactKinematics, TransientSlip};
use evsim_vehicle::VehicleModel;
use evsim_vehicle::motor::operating_point;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn model() -> VehicleModel {
    VehicleModel::load(&repo().join("models/three_wheel_ev.urdf"), None)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn hot(c: &mut Criterion) {
    let m = model();
    let tyre = m.wheels[0].tyre.clone();
    let mut state = TransientSlip::default();
    let kin = ContactKinematics {
        wheel_surface_speed_mps: 10.1,
        vx_mps: 10.0,
        vy_mps: 0.05,
    };
    c.bench_function("tyre: transient step + combined slip", |b| {
        b.iter(|| {
            state.step(
                black_box(&tyre),
                0.807,
                black_box(1000.0),
                black_box(kin),
                0.001,
            )
        })
    });

    let motor = m.wheels[2]
        .motor
        .clone()
        .map(|(_, p)| p)
        .unwrap_or_else(|| panic!("rear motor"));
    c.bench_function("pmsm: operating point (10)-(11)", |b| {
        b.iter(|| {
            operating_point(
                black_box(&motor),
                black_box(30.0),
                black_box(-10.0),
                black_box(200.0),
            )
        })
    });

    let drives = Drive::of_vehicle(&m);
    let wheels: Vec<WheelInput> = m
        .static_wheel_loads_n()
        .iter()
        .map(|z| WheelInput {
            driving_stiffness: 15.3,
            z_n: *z,
        })
        .collect();
    let mut dist = Distribution::default();
    c.bench_function("ems: practical algorithm (Steps 1-3), N = 3", |b| {
        b.iter(|| {
            distribute_into(
                &drives,
                &wheels,
                &RatioRule::Practical,
                &FluxRule::Practical,
                300.0,
                black_box(15.0),
                0.27,
                &mut dist,
            )
        })
    });
    c.bench_function("ems: Morimoto loss-minimising flux, N = 3", |b| {
        b.iter(|| {
            distribute_into(
                &drives,
                &wheels,
                &RatioRule::Practical,
                &FluxRule::LossMinimising,
                300.0,
                black_box(15.0),
                0.27,
                &mut dist,
            )
        })
    });

    let mut outer =
        OuterLoop::new(&OuterGains::default(), 0.001, true).unwrap_or_else(|e| panic!("{e}"));
    c.bench_function("ems: discrete outer loop (C_w + DOB)", |b| {
        b.iter(|| outer.step(black_box(40.0), black_box(39.9)))
    });

    let scenario =
        Scenario::load(&repo().join("scenarios/test2.toml"), &[]).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(&scenario).unwrap_or_else(|e| panic!("{e}"));
    c.bench_function("sim: one full step (NEDC, S3)", |b| {
        b.iter(|| {
            if sim.finished() {
                sim = Simulation::new(&scenario).unwrap_or_else(|e| panic!("{e}"));
            }
            sim.step()
        })
    });
}

criterion_group!(benches, hot);
criterion_main!(benches);
