//! The timed loop: the controller wakes at absolute deadlines `t_0 + k Ts`, takes the sample
//! if its measurement is in, holds the last torque if it is not, and records how late each
//! wake-up was.

use super::{AnswerStatus, Controller, Link, RequestKind, refused};
use crate::error::LabError;
use serde::Serialize;
use std::time::{Duration, Instant};
use supertwist_sim::Outcome;

/// The lateness of a timed run's wake-ups, in microseconds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Lateness {
    /// Deadlines the loop woke for.
    pub deadlines: u64,
    /// Deadlines at which the plant's answer had not come: the last torque was held.
    pub misses: u64,
    /// Median lateness (µs).
    pub p50_us: f64,
    /// 90th percentile (µs).
    pub p90_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// 99.9th percentile (µs).
    pub p999_us: f64,
    /// Largest (µs).
    pub max_us: f64,
    /// Median round trip of a request to its answer (µs).
    pub round_trip_p50_us: f64,
    /// 99th percentile round trip (µs).
    pub round_trip_p99_us: f64,
    /// Whether the loop ran under `SCHED_FIFO`.
    pub realtime: bool,
    /// The sample time (s).
    pub ts: f64,
}

/// A timed run's wake-ups.
#[derive(Clone, Debug, PartialEq)]
pub struct Timing {
    /// Each deadline's lateness (µs), in order.
    pub lateness_us: Vec<f64>,
    /// Each answered request's round trip (µs).
    pub round_trip_us: Vec<f64>,
    /// Their summary.
    pub summary: Lateness,
}

/// The `p`-th percentile of sorted `xs` (linear between order statistics, numpy's default).
fn percentile(xs: &[f64], p: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    let at = p / 100.0 * (xs.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    xs[lo] + (xs[hi] - xs[lo]) * (at - lo as f64)
}

fn summary(lateness: &[f64], round_trip: &[f64], misses: u64, realtime: bool, ts: f64) -> Lateness {
    let mut l = lateness.to_vec();
    l.sort_by(f64::total_cmp);
    let mut r = round_trip.to_vec();
    r.sort_by(f64::total_cmp);
    Lateness {
        deadlines: l.len() as u64,
        misses,
        p50_us: percentile(&l, 50.0),
        p90_us: percentile(&l, 90.0),
        p99_us: percentile(&l, 99.0),
        p999_us: percentile(&l, 99.9),
        max_us: l.last().copied().unwrap_or(0.0),
        round_trip_p50_us: percentile(&r, 50.0),
        round_trip_p99_us: percentile(&r, 99.0),
        realtime,
        ts,
    }
}

/// Puts this thread under `SCHED_FIFO`, or says why the system refuses; and locks the
/// process's memory where the system allows it (no page fault in the loop).
pub fn go_realtime() -> Result<(), LabError> {
    #[cfg(target_os = "linux")]
    {
        use nix::sys::mman::{MlockAllFlags, mlockall};
        // Best effort: without the permission the loop runs, only less sheltered.
        let _ = mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE);
    }
    #[cfg(unix)]
    {
        use thread_priority::{
            RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue,
            ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id,
        };
        let priority = ThreadPriorityValue::try_from(80u8).expect("80 is a priority");
        set_thread_priority_and_policy(
            thread_native_id(),
            ThreadPriority::Crossplatform(priority),
            ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
        )
        .map_err(|e| {
            refused(
                "--realtime",
                format!(
                    "the system refuses real-time scheduling (SCHED_FIFO): {e:?}; run as root, \
                     or give the user an rtprio limit (limits.conf) or CAP_SYS_NICE, or leave \
                     out --realtime"
                ),
            )
        })
    }
    #[cfg(not(unix))]
    Err(refused(
        "--realtime",
        "SCHED_FIFO is a POSIX policy; this system has none",
    ))
}

/// Sleeps until `deadline`, as an absolute wake-up where the system has one.
fn sleep_until(deadline: Instant) {
    let now = Instant::now();
    if deadline <= now {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};
        // `Instant` is CLOCK_MONOTONIC here: the deadline on that clock, slept to as an
        // absolute time, so a preemption before the call does not move it.
        if let Ok(mono) = clock_gettime(ClockId::CLOCK_MONOTONIC) {
            let left = deadline - now;
            let target = Duration::new(mono.tv_sec() as u64, mono.tv_nsec() as u32) + left;
            let ts = nix::sys::time::TimeSpec::from_duration(target);
            while clock_nanosleep(
                ClockId::CLOCK_MONOTONIC,
                ClockNanosleepFlags::TIMER_ABSTIME,
                &ts,
            )
            .is_err()
            {}
            return;
        }
    }
    std::thread::sleep(deadline - now);
}

/// The timed loop from the plant's first answer.
pub(super) fn run(
    c: &mut Controller,
    link: &mut Link,
    first: super::Answer,
    realtime: bool,
) -> Result<(Outcome, Option<String>, Timing), LabError> {
    if realtime {
        go_realtime()?;
    }
    let (samples, ts) = (c.job.setup().samples, c.job.setup().ts);
    let period = Duration::from_secs_f64(ts);
    // A margin before each deadline for the answer to be read and the sample computed.
    let margin = period / 10;
    let start = Instant::now() + Duration::from_millis(20);
    let mut lateness = Vec::with_capacity(samples);
    let mut round_trip = Vec::with_capacity(samples);
    let mut misses = 0;
    let mut answer = Some(first);
    let mut last = None;
    let mut k = 0;
    let mut wake = 0u64;
    // A plant gone for this many periods in a row ends the run.
    let patience = ((1.0 / ts) as u64).max(100);
    let mut unanswered = 0;
    let outcome = loop {
        let deadline = start + period * wake as u32;
        wake += 1;
        sleep_until(deadline);
        lateness.push((Instant::now() - deadline).as_secs_f64() * 1e6);
        let Some(a) = answer.take() else {
            // Late: the torque sent last is held; the request goes again (the plant answers
            // it, or applies it if it never came).
            misses += 1;
            unanswered += 1;
            if unanswered > patience {
                let why = format!(
                    "no answer from the plant at {} for {unanswered} periods (t = {} s)",
                    link.plant,
                    k as f64 * ts
                );
                return Ok((
                    finish(k),
                    Some(why),
                    timing(lateness, round_trip, misses, realtime, ts),
                ));
            }
            if let Some(q) = last {
                link.stats.retries += 1;
                link.send(&q).map_err(|e| refused("--plant", e))?;
                answer = wait(
                    link,
                    k as u64,
                    deadline + period - margin,
                    &mut round_trip,
                    Instant::now(),
                )
                .map_err(|e| refused("--plant", e))?;
            }
            continue;
        };
        unanswered = 0;
        match a.status {
            AnswerStatus::Diverged => {
                break Outcome {
                    samples: k,
                    diverged: Some(k as f64 * ts),
                };
            }
            AnswerStatus::Finished => break finish(samples),
            _ => {}
        }
        let record = c.sample(k, &a);
        if !c.bounded(record.u) {
            break Outcome {
                samples: k + 1,
                diverged: Some((k + 1) as f64 * ts),
            };
        }
        let q = link.request(RequestKind::Step, k as u64, record.t, record.u);
        let sent = Instant::now();
        link.send(&q).map_err(|e| refused("--plant", e))?;
        last = Some(q);
        k += 1;
        answer = wait(
            link,
            k as u64,
            deadline + period - margin,
            &mut round_trip,
            sent,
        )
        .map_err(|e| refused("--plant", e))?;
        if k == samples {
            // The last sample's step is sent; its answer (finished, or diverged) decides.
            if let Some(a) = answer
                && a.status == AnswerStatus::Diverged
            {
                break Outcome {
                    samples,
                    diverged: Some(samples as f64 * ts),
                };
            }
            break finish(samples);
        }
    };
    Ok((
        outcome,
        None,
        timing(lateness, round_trip, misses, realtime, ts),
    ))
}

fn finish(samples: usize) -> Outcome {
    Outcome {
        samples,
        diverged: None,
    }
}

fn timing(
    lateness: Vec<f64>,
    round_trip: Vec<f64>,
    misses: u64,
    realtime: bool,
    ts: f64,
) -> Timing {
    Timing {
        summary: summary(&lateness, &round_trip, misses, realtime, ts),
        lateness_us: lateness,
        round_trip_us: round_trip,
    }
}

/// The answer of sample `seq` if it comes before `until`, its round trip from `sent` kept.
fn wait(
    link: &mut Link,
    seq: u64,
    until: Instant,
    round_trip: &mut Vec<f64>,
    sent: Instant,
) -> Result<Option<super::Answer>, String> {
    let a = link.receive(seq, until)?;
    if a.is_some() {
        round_trip.push((Instant::now() - sent).as_secs_f64() * 1e6);
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::percentile;

    #[test]
    fn percentiles_interpolate_as_numpy_does() {
        let xs = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&xs, 50.0), 2.5);
        assert_eq!(percentile(&xs, 100.0), 4.0);
        assert_eq!(percentile(&xs, 0.0), 1.0);
        assert!((percentile(&xs, 90.0) - 3.7).abs() < 1e-12);
    }
}
