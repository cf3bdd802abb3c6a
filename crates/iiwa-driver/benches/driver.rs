//! Criterion benchmarks: FRI encode+decode, FK + Jacobian, dual-arm IK QP,
//! and the loopback jitter (reported by a short 1 ms session before the benches).

use std::hint::black_box;
use std::net::SocketAddr;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use iiwa_driver::fri::client::{ClientCommand, ClientSettings, ControlStep, FriClient};
use iiwa_driver::fri::codec::{
    CommandDecoder, CommandEncoder, CommandFrame, MonitoringDecoder, MonitoringEncoder,
    MonitoringFrame, MonitoringSnapshot,
};
use iiwa_driver::fri::proto::{
    ClientCommandMode, ConnectionQuality, ControlMode, SessionState, MAX_DATAGRAM_LEN,
};
use iiwa_driver::fri::sim::{SimController, SimSettings};
use iiwa_driver::ik::{ArmIkInput, ArmTarget, DifferentialIk, IkSettings};
use iiwa_driver::kinematics::{ArmKinematics, DualArmKinematics, EndFrame};
use iiwa_driver::JointVector;
use nalgebra::{Isometry3, Translation3};

fn home() -> JointVector {
    JointVector::from([0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0].map(f64::to_radians))
}

/// CPU time this thread has run, ns (Linux `/proc/thread-self/schedstat`).
/// Unlike criterion's wall-clock figures it excludes time spent descheduled,
/// which matters on a shared, oversubscribed machine.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Prints the mean on-CPU time per call of `f` over `n` calls.
fn report_cpu_time(name: &str, n: u32, mut f: impl FnMut()) {
    for _ in 0..n / 10 {
        f();
    }
    let (Some(t0), wall) = (thread_cpu_ns(), std::time::Instant::now()) else {
        return;
    };
    for _ in 0..n {
        f();
    }
    if let Some(t1) = thread_cpu_ns() {
        println!(
            "cpu-time {name}: {:.3} us/call on CPU ({:.3} us/call wall), {n} calls",
            (t1 - t0) as f64 / f64::from(n) / 1e3,
            wall.elapsed().as_secs_f64() / f64::from(n) * 1e6
        );
    }
}

fn bench_codec(c: &mut Criterion) {
    let q = home();
    let frame = MonitoringFrame {
        sequence_counter: 12,
        reflected_sequence_counter: 11,
        session_state: SessionState::CommandingActive,
        quality: ConnectionQuality::Excellent,
        send_period_ms: 1,
        receive_multiplier: 1,
        measured_position: q,
        measured_torque: q * 10.0,
        commanded_position: q,
        commanded_torque: q * 10.0,
        external_torque: q,
        ipo_position: q,
        client_command_mode: ClientCommandMode::Position,
        control_mode: ControlMode::JointImpedanceControlMode,
        tracking_performance: 1.0,
        timestamp: (1, 2),
    };
    let mut menc = MonitoringEncoder::new();
    let mut mdec = MonitoringDecoder::new();
    let mut cenc = CommandEncoder::new();
    let mut cdec = CommandDecoder::new();
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let mut pair = || {
        let n = menc.encode(black_box(&frame), &mut buf).unwrap_or(0);
        let snap = mdec.decode(&buf[..n]).ok();
        let cmd = CommandFrame {
            sequence_counter: 3,
            reflected_sequence_counter: snap.map_or(0, |s| s.sequence_counter),
            joint_position: snap.map(|s| s.measured_position),
            wrench: None,
            torque: None,
        };
        let n = cenc.encode(&cmd, &mut buf).unwrap_or(0);
        black_box(cdec.decode(&buf[..n]).ok());
    };
    c.bench_function("fri/encode+decode monitoring+command pair", |b| {
        b.iter(&mut pair)
    });
    report_cpu_time("fri/encode+decode pair", 200_000, &mut pair);
}

fn bench_kinematics(c: &mut Criterion) {
    let arm = ArmKinematics::iiwa14().unwrap_or_else(|e| panic!("{e}"));
    let q = JointVector::from([10.0, -20.0, 30.0, -40.0, 50.0, 60.0, -70.0].map(f64::to_radians));
    c.bench_function("kinematics/flange pose + 6x7 Jacobian", |b| {
        b.iter(|| black_box(arm.pose_jacobian(black_box(&q), EndFrame::Flange)))
    });
    report_cpu_time("kinematics/pose + Jacobian", 1_000_000, || {
        black_box(arm.pose_jacobian(black_box(&q), EndFrame::Flange));
    });
}

fn bench_ik(c: &mut Criterion) {
    let dual = DualArmKinematics::side_by_side().unwrap_or_else(|e| panic!("{e}"));
    let mut ik = DifferentialIk::new(
        vec![dual.left.clone(), dual.right.clone()],
        IkSettings::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let inputs = [0usize, 1].map(|a| {
        let arm = dual.arms()[a];
        let p = arm.pose(&home(), EndFrame::Tool);
        let target = Isometry3::from_parts(
            Translation3::from(p.translation.vector + nalgebra::Vector3::new(0.05, 0.02, -0.03)),
            p.rotation,
        );
        ArmIkInput {
            q: home(),
            previous_velocity: JointVector::zeros(),
            rest: home(),
            target: ArmTarget::pose(target),
        }
    });
    if let Ok((_, report)) = ik.solve_dual(&inputs, 0.001) {
        println!(
            "ik/dual-arm QP: {:?}, {} Clarabel iterations",
            report.status, report.iterations
        );
    }
    c.bench_function("ik/dual-arm QP (14 variables, 28 bounds)", |b| {
        b.iter(|| black_box(ik.solve_dual(black_box(&inputs), 0.001).ok()))
    });
    report_cpu_time("ik/dual-arm QP", 5_000, || {
        black_box(ik.solve_dual(black_box(&inputs), 0.001).ok());
    });
}

struct Hold;
impl ControlStep for Hold {
    fn command(&mut self, _s: &MonitoringSnapshot, _c: &mut ClientCommand) {}
}

/// Runs a 2 s, 1 ms loopback session and prints its jitter (not a criterion timing).
fn report_loopback_jitter() {
    let mut settings = ClientSettings::default();
    settings.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
    let Ok(mut client) = FriClient::bind(settings) else {
        return;
    };
    let Ok(addr) = client.local_addr() else {
        return;
    };
    let mut sim_settings = SimSettings::default();
    sim_settings.client_addr = addr;
    sim_settings.bind_addr = SocketAddr::from(([127, 0, 0, 1], 0));
    sim_settings.period_ms = 1;
    sim_settings.duration_s = 2.0;
    let Ok(mut sim) = SimController::new(sim_settings) else {
        return;
    };
    let handle = std::thread::spawn(move || sim.run());
    let stats = client.run(&mut Hold, Duration::from_secs(6));
    let summary = handle.join();
    if let (Ok(stats), Ok(Ok(summary))) = (stats, summary) {
        println!(
            "loopback 1 ms, 2 s: {} cycles, {} answers, {} missed, arrival jitter mean {:.1} us / max {:.1} us, \
             send lateness max {:.1} us, turnaround mean {:.1} us / max {:.1} us",
            summary.cycles_sent,
            summary.answers_received,
            stats.missed_cycles,
            stats.arrival.jitter.mean * 1e6,
            stats.arrival.jitter.max * 1e6,
            summary.send_lateness_s.max * 1e6,
            stats.turnaround.mean * 1e6,
            stats.turnaround.max * 1e6,
        );
    }
}

fn bench_loopback(_c: &mut Criterion) {
    report_loopback_jitter();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30)
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench_codec, bench_kinematics, bench_ik, bench_loopback
}
criterion_main!(benches);
