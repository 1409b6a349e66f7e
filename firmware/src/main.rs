//! supertwist's controllers on a Cortex-M board (QEMU's MPS2 AN386, a Cortex-M4F; AN385, a
//! Cortex-M3, for `thumbv7m-none-eabi`; AN500, a Cortex-M7): the measurements a `supertwist
//! paper --precision both` logged go through the paper's STA on joint 1 and its RBF-STA on
//! joint 2, each in f64 and in f32, built with `supertwist-core` alone (no allocation, no
//! operating system). Each torque is reported over semihosting as the bits of its f64 (an f32
//! widened, exactly), for the host to compare with the run's log (`check.py`), with each
//! controller's instructions per update, its stack and its size.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use supertwist_core::{
    AdaptiveLaws, Controller, Float, Measured, ModelController, Network, NominalModel,
    RbfController, Sample, StaGains, Switching,
};

/// `[r, theta, theta_dot, phi]` per sample, little-endian f64 (build.rs).
static JOINT1: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/joint1_sta.bin"));
static JOINT2: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/joint2_rbf-sta.bin"));
/// The same of the f32 twins' runs, each value rounded to f32 (build.rs).
static JOINT1_F32: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/joint1_sta-f32.bin"));
static JOINT2_F32: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/joint2_rbf-sta-f32.bin"));

/// Ts of the paper's experiment (s).
const TS: f64 = 1e-3;

/// A number type the replayed measurements come in.
trait Stored: Float {
    /// Bytes a value takes.
    const BYTES: usize;
    fn read(bytes: &[u8]) -> Self;
}

impl Stored for f64 {
    const BYTES: usize = 8;
    fn read(b: &[u8]) -> Self {
        f64::from_le_bytes(b.try_into().unwrap())
    }
}

impl Stored for f32 {
    const BYTES: usize = 4;
    fn read(b: &[u8]) -> Self {
        f32::from_le_bytes(b.try_into().unwrap())
    }
}

fn samples<T: Stored>(data: &'static [u8]) -> impl Iterator<Item = Sample<T>> {
    data.chunks_exact(4 * T::BYTES).map(|s| {
        let f = |i: usize| T::read(&s[T::BYTES * i..T::BYTES * (i + 1)]);
        Sample {
            r: f(0),
            // The paper's square wave: its derivatives are zero (docs/spec.md §2).
            r_dot: T::splat(0.0),
            r_ddot: T::splat(0.0),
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
/// in all (the reading's own cost, `overhead` a reading, taken off), then its stack and size.
fn replay<T: Stored, C: Controller<T>>(name: &str, c: &C, data: &'static [u8], overhead: u32) {
    let mut state = c.initial_state();
    let mut ticks = 0u64;
    let mut n = 0u64;
    for (k, s) in samples::<T>(data).enumerate() {
        // Opaque values on both sides of the window: the update can move neither out of it
        // nor the sample's decoding into it.
        let s = black_box(s);
        let start = SYST::get_current();
        let out = black_box(c.update(&mut state, &s));
        ticks += u64::from(ticks_since(start).saturating_sub(overhead));
        n += 1;
        hprintln!("{} {} {:016x}", name, k, out.u.lane(0).to_bits());
    }
    hprintln!("ticks {} {} {}", name, n, ticks);
    let s = samples::<T>(data).nth(1).unwrap();
    // Through a function pointer the optimizer cannot see through: the update is a call of
    // its own, whose frames are all below the stack pointer `stack_use` starts from.
    let update: fn(&C, &mut C::State, &Sample<T>) = black_box(update_once::<T, C>);
    let stack = stack_use(|| update(c, &mut state, &s));
    hprintln!(
        "memory {} {} {} {}",
        name,
        stack,
        core::mem::size_of::<C>(),
        core::mem::size_of::<C::State>()
    );
}

/// One update, never inlined.
#[inline(never)]
fn update_once<T: Float, C: Controller<T>>(c: &C, state: &mut C::State, s: &Sample<T>) {
    black_box(c.update(state, s));
}

/// The stack `f` uses below the caller's, in bytes: the 8 KiB below the stack pointer are
/// painted with a pattern, `f` runs, and the deepest word it overwrote is found.
#[inline(never)]
fn stack_use(f: impl FnOnce()) -> usize {
    const PAINT: u32 = 0xa5c3_5a3c;
    const WORDS: usize = 2048;
    let sp = cortex_m::register::msp::read() as usize;
    let top = sp & !3;
    let bottom = top - 4 * WORDS;
    for a in (bottom..top).step_by(4) {
        // SAFETY: the 8 KiB below the stack pointer are the stack's free part (memory.x
        // gives it 4 MiB, and nothing else runs: no interrupt is enabled); nothing lives
        // there until `f` is called.
        unsafe { core::ptr::write_volatile(a as *mut u32, PAINT) };
    }
    f();
    let deepest = (bottom..top)
        .step_by(4)
        // SAFETY: as above; the words are read back, not kept.
        .find(|&a| unsafe { core::ptr::read_volatile(a as *const u32) } != PAINT)
        .unwrap_or(top);
    sp - deepest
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
    replay::<f64, _>("joint1_sta", &sta, JOINT1, overhead);
    replay::<f64, _>("joint2_rbf-sta", &rbf, JOINT2, overhead);
    // The same controllers in f32: each gain rounded once, here as on the host.
    replay::<f32, _>(
        "joint1_sta-f32",
        &sta.to_f32().unwrap(),
        JOINT1_F32,
        overhead,
    );
    replay::<f32, _>(
        "joint2_rbf-sta-f32",
        &rbf.to_f32().unwrap(),
        JOINT2_F32,
        overhead,
    );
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
