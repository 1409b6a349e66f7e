//! supertwist's controllers on a Cortex-M board (QEMU's MPS2 AN386, a Cortex-M4F; AN385, a
//! Cortex-M3, for `thumbv7m-none-eabi`): the measurements a `supertwist run paper` logged go
//! through the paper's STA on joint 1 and its RBF-STA on joint 2, built with
//! `supertwist-core` alone (no allocation, no operating system), and each torque is reported
//! over semihosting as the bits of its f64, for the host to compare with the run's log
//! (`check.py`).
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use supertwist_core::{
    AdaptiveLaws, Controller, Measured, ModelController, Network, NominalModel, RbfController,
    Sample, StaGains, Switching,
};

/// `[r, theta, theta_dot, phi]` per sample, little-endian f64 (build.rs).
static JOINT1: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/joint1_sta.bin"));
static JOINT2: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/joint2_rbf-sta.bin"));

/// Ts of the paper's experiment (s).
const TS: f64 = 1e-3;

fn samples(data: &'static [u8]) -> impl Iterator<Item = Sample> {
    data.chunks_exact(32).map(|s| {
        let f = |i: usize| f64::from_le_bytes(s[8 * i..8 * i + 8].try_into().unwrap());
        Sample {
            r: f(0),
            // The paper's square wave: its derivatives are zero (docs/spec.md §2).
            r_dot: 0.0,
            r_ddot: 0.0,
            y: Measured {
                theta: f(1),
                theta_dot: f(2),
                phi: f(3),
            },
        }
    })
}

/// SysTick ticks from `start` to now (it counts down, 24 bits, from its reload).
fn ticks_since(start: u32) -> u32 {
    start.wrapping_sub(SYST::get_current()) & 0x00ff_ffff
}

/// Steps `c` through `data`, reporting each torque, then the SysTick ticks its updates took
/// in all (the reading's own cost, `overhead` a reading, taken off).
fn replay<C: Controller>(name: &str, c: &C, data: &'static [u8], overhead: u32) {
    let mut state = c.initial_state();
    let mut ticks = 0u64;
    let mut n = 0u64;
    for (k, s) in samples(data).enumerate() {
        // Opaque values on both sides of the window: the update can move neither out of it
        // nor the sample's decoding into it.
        let s = black_box(s);
        let start = SYST::get_current();
        let out = black_box(c.update(&mut state, &s));
        ticks += u64::from(ticks_since(start).saturating_sub(overhead));
        n += 1;
        hprintln!("{} {} {:016x}", name, k, out.u.to_bits());
    }
    hprintln!("ticks {} {} {}", name, n, ticks);
}

#[entry]
fn main() -> ! {
    let mut p = cortex_m::Peripherals::take().unwrap();
    p.SYST.set_clock_source(SystClkSource::Core);
    p.SYST.set_reload(0x00ff_ffff);
    p.SYST.clear_current();
    p.SYST.enable_counter();
    // What a reading costs, and a calibration: a loop of known length.
    let start = SYST::get_current();
    let overhead = ticks_since(start);
    let start = SYST::get_current();
    for _ in 0..1_000_000 {
        cortex_m::asm::nop();
    }
    hprintln!("calibration {} {}", overhead, ticks_since(start));
    // scenarios/paper.toml: joint 1's STA on the nominal model of Table 1.
    let sta = ModelController::try_new(
        10.0,
        Switching::super_twisting(50.0, 300.0).unwrap(),
        NominalModel::flexible_joint(0.0637, 4.5, 9.0).unwrap(),
        TS,
    )
    .unwrap();
    replay("joint1_sta", &sta, JOINT1, overhead);
    // Joint 2's RBF-STA: 9 neurons on the paper's grid of span 0.4, widths 5.
    let w = [
        0.08147, 0.09058, 0.01270, 0.09134, 0.06324, 0.00975, 0.02785, 0.05469, 0.09575,
    ];
    let rbf = RbfController::rbf_sta(
        StaGains {
            k: 10.0,
            lambda1: 10.0,
            lambda2: 110.0,
        },
        AdaptiveLaws::paper(0.001, 0.01, 0.01),
        Network::try_grid(w, 5.0, 0.4).unwrap(),
        NominalModel::flexible_joint(0.0035, 0.5, 4.0).unwrap(),
        TS,
    )
    .unwrap();
    replay("joint2_rbf-sta", &rbf, JOINT2, overhead);
    debug::exit(debug::EXIT_SUCCESS);
    // Where no debugger ends the run: wait for interrupts, of which there are none.
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
