//! Loops stepped by their caller, one sample at a time, owning all they use: what a
//! co-simulation master (an FMU's `doStep`) drives between its communication points.
//!
//! [`Live`] is a whole run of one joint, in the order [`crate::simulate`] runs it (the same
//! [`crate::sample`] code, so the same numbers); [`LivePlant`] is its plant's half: the
//! plant, its integrator, its disturbance and the sensor, with the torque given at each
//! sample.

use crate::coupled::{Coupled, Integrating, Moving};
use crate::disturbance::DisturbanceSignal;
use crate::dynamics::Dynamics;
use crate::error::SimError;
use crate::integrator::Stepper;
use crate::law::LawState;
use crate::run::{Checked, DIVERGENCE_LIMIT, Outcome, Record, Setup};
use crate::sample::{self, Advance, Joint, JointLoop, JointState, Sampled, Watch};
use crate::sensor::SensorState;
use crate::simulate::Alone;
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
    /// Where a step reports its sample (kept: no allocation per sample).
    latest: Latest,
}

/// Keeps the record of the sample just taken, of each joint.
#[derive(Clone, Debug)]
struct Latest(Vec<Option<Record>>);

impl Watch<f64> for Latest {
    fn init(&mut self, _joint: usize, _lane: usize, _setup: &Setup, _law: &crate::Law) {}
    #[inline(always)]
    fn sample<J: Joint<f64>>(&mut self, joint: usize, r: &Sampled<f64>, _: &mut J, _: &[bool]) {
        self.0[joint] = Some(r.record());
    }
    fn finish(&mut self, _: usize, _: usize, _: &Outcome, _: &LawState) {}
}

/// The record before any sample is taken.
fn no_record() -> Record {
    Record::default()
}

/// Why a loop that just took sample `k` of `samples` cannot take the next, if it cannot.
fn stop_after(k: usize, ok: bool, samples: usize, ts: f64) -> Option<Stop> {
    if !ok {
        Some(Stop::Diverged((k + 1) as f64 * ts))
    } else if k + 1 >= samples {
        Some(Stop::Finished)
    } else {
        None
    }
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
            record: no_record(),
            stop: None,
            latest: Latest(vec![None]),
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
        let ok = sample::step(
            &mut plant,
            &mut self.x,
            &mut joints,
            (k, setup.ts),
            &mut [0.0],
            &[true],
            &mut self.latest,
        ) != 0.0;
        self.record = self.latest.0[0].expect("a step reports its sample");
        self.stop = stop_after(k, ok, setup.samples, setup.ts);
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
    /// over `[t_k, t_k+1)` with the setup's own disturbance acting, then the divergence test;
    /// then the next sample's measurement. The last sample's step is taken and tested, as
    /// the simulator takes it, and answers [`Stop::Finished`] (or [`Stop::Diverged`]): there
    /// is no sample after it to measure.
    pub fn step(&mut self, u: f64) -> Result<(), Stop> {
        if let Some(stop) = self.stop {
            return Err(stop);
        }
        let t = self.k as f64 * self.setup.ts;
        self.stepper
            .advance(&self.setup.plant, &mut self.x, t, u, &self.disturbance);
        self.k += 1;
        let stop = if !self.x.iter().all(|v| v.abs() <= DIVERGENCE_LIMIT) {
            Some(Stop::Diverged(self.k as f64 * self.setup.ts))
        } else if self.k >= self.setup.samples {
            Some(Stop::Finished)
        } else {
            None
        };
        if let Some(stop) = stop {
            self.stop = Some(stop);
            return Err(stop);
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

/// A coupled run ([`Coupled`]: one plant of several joints, a controller each), a sample at
/// a time, as [`Coupled::simulate`] runs it. After [`LiveCoupled::start`], the records are
/// those of sample 0, one per joint.
#[derive(Clone, Debug)]
pub struct LiveCoupled<P> {
    run: Coupled<P>,
    joints: Vec<JointState<'static>>,
    integrating: Integrating<f64, Vec<f64>>,
    x: Vec<f64>,
    u: Vec<f64>,
    records: Vec<Record>,
    stop: Option<Stop>,
    /// Where a step reports each joint's sample (kept: no allocation per sample).
    latest: Latest,
}

impl<P: Dynamics> LiveCoupled<P> {
    /// The run at `t = 0`, sample 0 taken.
    pub fn start(run: Coupled<P>) -> Self {
        let joints = run
            .joints()
            .iter()
            .map(|c| {
                let setup = c.setup();
                JointState::start(
                    setup,
                    c.law(),
                    setup.disturbance.clone().into_signal(setup.ts),
                )
                .expect("a checked run passes the checks the loop makes")
            })
            .collect();
        let first = run.joints()[0].setup();
        let disturbances: Vec<_> = run
            .joints()
            .iter()
            .map(|c| &c.setup().disturbance)
            .collect();
        let integrating =
            Integrating::start(run.plant(), run.integrator(), first.ts, &disturbances);
        let n = run.joints().len();
        let mut live = LiveCoupled {
            x: vec![0.0; run.plant().states()],
            u: vec![0.0; n],
            records: vec![no_record(); n],
            latest: Latest(vec![None; n]),
            run,
            joints,
            integrating,
            stop: None,
        };
        live.take(0);
        live
    }

    /// Takes sample `k`: each joint's record, and the plant advanced to `t_k+1`. The joints'
    /// loop views are an array on the stack for up to four joints (no allocation per sample,
    /// for a loop that runs against a clock), a `Vec` beyond.
    fn take(&mut self, k: usize) {
        let run = &self.run;
        let (ts, samples) = (run.joints()[0].setup().ts, run.joints()[0].setup().samples);
        let n = self.joints.len();
        let mut views = run
            .joints()
            .iter()
            .zip(&mut self.joints)
            .map(|(c, live)| JointLoop::new(c.setup(), c.law(), live));
        let mut plant = Moving {
            plant: run.plant(),
            int: &mut self.integrating,
        };
        let (x, u, latest) = (&mut self.x, &mut self.u, &mut self.latest);
        let mut step = |joints: &mut [JointLoop]| {
            sample::step(&mut plant, x, joints, (k, ts), u, &[true], latest) != 0.0
        };
        let ok = match n {
            1 => step(&mut gather::<_, 1>(&mut views)),
            2 => step(&mut gather::<_, 2>(&mut views)),
            3 => step(&mut gather::<_, 3>(&mut views)),
            4 => step(&mut gather::<_, 4>(&mut views)),
            _ => step(&mut views.collect::<Vec<_>>()),
        };
        for (r, l) in self.records.iter_mut().zip(&self.latest.0) {
            *r = l.expect("a step reports every joint's sample");
        }
        self.stop = stop_after(k, ok, samples, ts);
    }

    /// The next sample, if the run goes on: each joint's record.
    pub fn step(&mut self) -> Result<&[Record], Stop> {
        if let Some(stop) = self.stop {
            return Err(stop);
        }
        self.take(self.records[0].k + 1);
        Ok(&self.records)
    }

    /// The latest sample's record of each joint.
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// The run.
    pub fn run(&self) -> &Coupled<P> {
        &self.run
    }
}

/// A coupled plant with each joint's disturbance and sensor (those of the joint's run in a
/// [`Coupled`]), its torques given at each sample: [`LivePlant`] for a plant of several
/// joints.
#[derive(Clone, Debug)]
pub struct LiveCoupledPlant<P> {
    run: Coupled<P>,
    sensors: Vec<SensorState>,
    disturbances: Vec<DisturbanceSignal<'static>>,
    integrating: Integrating<f64, Vec<f64>>,
    x: Vec<f64>,
    k: usize,
    measured: Vec<Measured>,
    stop: Option<Stop>,
}

impl<P: Dynamics> LiveCoupledPlant<P> {
    /// The plant of `run` at `t = 0`, measured (its controllers are not used).
    pub fn start(run: Coupled<P>) -> Result<Self, SimError> {
        let first = run.joints()[0].setup();
        let (ts, n) = (first.ts, run.joints().len());
        let sensors = run
            .joints()
            .iter()
            .map(|c| c.setup().sensor.start(ts))
            .collect::<Result<_, _>>()?;
        let disturbances = run
            .joints()
            .iter()
            .map(|c| c.setup().disturbance.clone().into_signal(ts))
            .collect();
        let sources: Vec<_> = run
            .joints()
            .iter()
            .map(|c| &c.setup().disturbance)
            .collect();
        let integrating = Integrating::start(run.plant(), run.integrator(), ts, &sources);
        let mut plant = LiveCoupledPlant {
            x: vec![0.0; run.plant().states()],
            measured: vec![Measured::default(); n],
            run,
            sensors,
            disturbances,
            integrating,
            k: 0,
            stop: None,
        };
        plant.measure();
        Ok(plant)
    }

    fn measure(&mut self) {
        for (j, (d, s)) in self
            .disturbances
            .iter_mut()
            .zip(&mut self.sensors)
            .enumerate()
        {
            d.begin_sample(self.k);
            self.measured[j] = s.measure(&self.run.plant().joint_state(&self.x, j));
        }
    }

    /// The torques `u` (one per joint, N·m, any disturbance of the caller's added) held over
    /// `[t_k, t_k+1)` with each joint's own disturbance acting; then the next measurement.
    /// The last sample's step answers as [`LivePlant::step`]'s does.
    pub fn step(&mut self, u: &[f64]) -> Result<(), Stop> {
        if let Some(stop) = self.stop {
            return Err(stop);
        }
        let ts = self.run.joints()[0].setup().ts;
        let samples = self.run.joints()[0].setup().samples;
        let mut plant = Moving {
            plant: self.run.plant(),
            int: &mut self.integrating,
        };
        plant.advance(&mut self.x, self.k as f64 * ts, u, &self.disturbances[..]);
        self.k += 1;
        let stop = if plant.within_limit(&self.x) == 0.0 {
            Some(Stop::Diverged(self.k as f64 * ts))
        } else if self.k >= samples {
            Some(Stop::Finished)
        } else {
            None
        };
        if let Some(stop) = stop {
            self.stop = Some(stop);
            return Err(stop);
        }
        self.measure();
        Ok(())
    }

    /// Joint `j`'s true `[θ, θ̇, φ, φ̇]` at the current sample.
    pub fn outputs(&self, j: usize) -> [f64; 4] {
        self.run.plant().joint_state(&self.x, j)
    }

    /// What joint `j`'s sensor reads at the current sample.
    pub fn measured(&self, j: usize) -> Measured {
        self.measured[j]
    }

    /// Joint `j`'s own disturbance `L(t_k)` at the current sample (N·m).
    pub fn disturbance(&self, j: usize) -> f64 {
        self.disturbances[j].at_sample()
    }

    /// The current sample `k`.
    pub fn sample(&self) -> usize {
        self.k
    }

    /// The run whose plant this is.
    pub fn run(&self) -> &Coupled<P> {
        &self.run
    }
}

/// The first `N` items of `items`, as an array.
fn gather<T, const N: usize>(items: &mut impl Iterator<Item = T>) -> [T; N] {
    core::array::from_fn(|_| items.next().expect("one item for each of N"))
}
