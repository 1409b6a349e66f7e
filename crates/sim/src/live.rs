//! Loops stepped by their caller, one sample at a time, owning all they use: what a
//! co-simulation master (an FMU's `doStep`) drives between its communication points.
//!
//! [`Live`] is a whole run of one joint, in the order [`crate::simulate`] runs it (the same
//! [`crate::sample`] code, so the same numbers); [`LivePlant`] is its plant's half: the
//! plant, its integrator, its disturbance and the sensor, with the torque given at each
//! sample.

use crate::disturbance::DisturbanceSignal;
use crate::error::SimError;
use crate::integrator::Stepper;
use crate::law::LawState;
use crate::run::{Alone, Checked, DIVERGENCE_LIMIT, Outcome, Record, Setup};
use crate::sample::{self, JointLoop, JointState, Watch};
use crate::sensor::SensorState;
use supertwist_core::Measured;

/// Why a live loop cannot take another sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stop {
    /// The run diverged at this time (s): a state beyond [`DIVERGENCE_LIMIT`] or not finite.
    Diverged(f64),
    /// Every sample of the scenario's duration has been taken.
    Finished,
}

/// A run of one joint, a sample at a time. After [`Live::start`], [`Live::record`] is sample
/// 0's record (what row 0 of the run's CSV holds); each [`Live::step`] takes the next.
#[derive(Clone, Debug)]
pub struct Live {
    run: Checked,
    joint: JointState<'static>,
    stepper: Stepper,
    /// The plant's state at the next sample.
    x: [f64; 4],
    /// The latest sample's record.
    record: Record,
    /// Why the next step cannot be taken, if it cannot.
    stop: Option<Stop>,
}

/// Keeps the record of the sample just taken.
struct Latest(Option<Record>);

impl Watch for Latest {
    fn init(&mut self, _joint: usize, _setup: &Setup, _law: &crate::Law) {}
    #[inline(always)]
    fn sample(&mut self, _joint: usize, record: &Record, _state: &LawState) {
        self.0 = Some(*record);
    }
    fn finish(&mut self, _joint: usize, _outcome: &Outcome, _state: &LawState) {}
}

impl Live {
    /// The run at `t = 0`, sample 0 taken.
    pub fn start(run: Checked) -> Live {
        let setup = run.setup();
        let joint = JointState::start(
            setup,
            run.law(),
            setup.disturbance.clone().into_signal(setup.ts),
        )
        .expect("a checked run passes the checks the loop makes");
        let stepper = setup
            .integrator
            .start_for(&setup.plant, setup.ts, &setup.disturbance)
            .expect("a checked run passes the checks the loop makes");
        let mut live = Live {
            run,
            joint,
            stepper,
            x: [0.0; 4],
            record: Record {
                k: 0,
                t: 0.0,
                reference: (0.0, 0.0, 0.0),
                segment: 0,
                since_segment: 0.0,
                x: [0.0; 4],
                y: Measured::default(),
                out: Default::default(),
                u: 0.0,
                disturbance: 0.0,
            },
            stop: None,
        };
        live.take(0);
        live
    }

    /// Takes sample `k`: its record, and the plant advanced to `t_k+1`.
    fn take(&mut self, k: usize) {
        let (setup, law) = (self.run.setup(), self.run.law());
        let mut joints = [JointLoop::new(setup, law, &mut self.joint)];
        let mut plant = Alone {
            plant: &setup.plant,
            stepper: &mut self.stepper,
        };
        let mut latest = Latest(None);
        let ok = sample::step(
            &mut plant,
            &mut self.x,
            &mut joints,
            (k, setup.ts),
            &mut [0.0],
            &mut latest,
        );
        self.record = latest.0.expect("a step reports its sample");
        self.stop = if !ok {
            Some(Stop::Diverged((k + 1) as f64 * setup.ts))
        } else if k + 1 >= setup.samples {
            Some(Stop::Finished)
        } else {
            None
        };
    }

    /// The next sample, if the run goes on.
    pub fn step(&mut self) -> Result<&Record, Stop> {
        if let Some(stop) = self.stop {
            return Err(stop);
        }
        self.take(self.record.k + 1);
        Ok(&self.record)
    }

    /// The latest sample's record.
    pub fn record(&self) -> &Record {
        &self.record
    }

    /// The controller's state after the latest sample.
    pub fn law_state(&self) -> &LawState {
        self.joint.law_state()
    }

    /// The run.
    pub fn run(&self) -> &Checked {
        &self.run
    }

    /// Why the next step cannot be taken, if it cannot.
    pub fn stopped(&self) -> Option<Stop> {
        self.stop
    }
}

/// The plant of a run of one joint with its integrator, disturbance and sensor, its torque
/// given at each sample: steps 1 and 5 of the loop (docs/spec.md §4), the controller's
/// steps left to the caller. After [`LivePlant::start`], the outputs are those at `t = 0`;
/// [`LivePlant::step`] holds a torque over one sample.
#[derive(Clone, Debug)]
pub struct LivePlant {
    setup: Setup,
    sensor: SensorState,
    disturbance: DisturbanceSignal<'static>,
    stepper: Stepper,
    x: [f64; 4],
    k: usize,
    measured: Measured,
    stop: Option<Stop>,
}

impl LivePlant {
    /// The plant of `setup` at `t = 0`, measured.
    pub fn start(setup: Setup) -> Result<LivePlant, SimError> {
        setup.validate()?;
        let stepper = setup
            .integrator
            .start_for(&setup.plant, setup.ts, &setup.disturbance)?;
        let mut plant = LivePlant {
            sensor: setup.sensor.start(setup.ts)?,
            disturbance: setup.disturbance.clone().into_signal(setup.ts),
            stepper,
            x: [0.0; 4],
            k: 0,
            measured: Measured::default(),
            stop: None,
            setup,
        };
        plant.measure();
        Ok(plant)
    }

    /// Step 1 at the current sample: its disturbance begins, the sensor reads the plant.
    fn measure(&mut self) {
        self.disturbance.begin_sample(self.k);
        self.measured = self.sensor.measure(&self.setup.plant.outputs(&self.x));
    }

    /// Step 5: `u` (N·m, the applied torque with any disturbance of the caller's added) held
    /// over `[t_k, t_k+1)` with the setup's own disturbance acting; then the next sample's
    /// measurement.
    pub fn step(&mut self, u: f64) -> Result<(), Stop> {
        if let Some(stop) = self.stop {
            return Err(stop);
        }
        let t = self.k as f64 * self.setup.ts;
        self.stepper
            .advance(&self.setup.plant, &mut self.x, t, u, &self.disturbance);
        self.k += 1;
        if !self.x.iter().all(|v| v.abs() <= DIVERGENCE_LIMIT) {
            let stop = Stop::Diverged(self.k as f64 * self.setup.ts);
            self.stop = Some(stop);
            return Err(stop);
        }
        if self.k + 1 >= self.setup.samples {
            self.stop = Some(Stop::Finished);
        }
        self.measure();
        Ok(())
    }

    /// The true `[θ, θ̇, φ, φ̇]` at the current sample.
    pub fn outputs(&self) -> [f64; 4] {
        self.setup.plant.outputs(&self.x)
    }

    /// What the sensor reads at the current sample.
    pub fn measured(&self) -> Measured {
        self.measured
    }

    /// The setup's own disturbance `L(t_k)` at the current sample (N·m).
    pub fn disturbance(&self) -> f64 {
        self.disturbance.at_sample()
    }

    /// The current sample `k`.
    pub fn sample(&self) -> usize {
        self.k
    }

    /// The setup.
    pub fn setup(&self) -> &Setup {
        &self.setup
    }
}
