#ifndef SUPERTWIST_H
#define SUPERTWIST_H

/* Generated from crates/capi/src/lib.rs by cbindgen (the test `header_is_the_rusts` checks it). Do not edit. */

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

// What a call did.
typedef enum StStatus {
  // It worked.
  ST_STATUS_OK = 0,
  // A parameter, scenario text or argument cannot be used; the message says which key and
  // what is allowed.
  ST_STATUS_INVALID = 1,
  // A pointer that must not be null was null.
  ST_STATUS_NULL = 2,
  // Something went wrong inside the library (a bug: please report the message).
  ST_STATUS_INTERNAL = 3,
  // The sample was refused: an input is not a finite number, or the update would make the
  // torque non-finite or the controller's state non-finite or beyond 1e6 (it diverges,
  // as the simulator's divergence test says). Nothing
  // changed: the state is as before the call, `*u` is not written, and
  // `st_controller_error` says which.
  ST_STATUS_REFUSED = 4,
} StStatus;

// A controller and its state. Opaque to C.
typedef struct StController StController;

// What the controller's last step computed, and its state after it.
typedef struct StState {
  // The torque of the last step (N·m).
  double u;
  // Its tracking error `e` (rad).
  double e;
  // Its `e_dot` (rad/s).
  double e_dot;
  // Its sliding variable `zeta` (rad/s).
  double zeta;
  // Its estimate `f_hat` (rad/s²): the network's, or the nominal model's.
  double f_hat;
  // The super-twisting integral `v` (0 for first-order laws).
  double v;
  // Samples stepped since creation or the last reset.
  uint64_t samples;
  // Neurons of the network (0 without one).
  size_t neurons;
} StState;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

// Builds a controller from `scenario`, the TOML text of a one-joint scenario whose first
// controller it is: its gains, learning rates and safeguards with the keys of scenario files
// (docs/scenarios.md), its nominal model in `[joints.plant]`, `ts` its sample time. On
// success `*out` is the new controller (free it with `st_controller_free`); on failure
// `*out` is null and `error` (if not null, `error_len` bytes) holds the one-line message,
// e.g. `joints[0].controllers[0].lambda2: must be a finite number > 0, got -1`.
//
// # Safety
//
// `scenario` is a NUL-terminated string; `out` points to a writable pointer; `error` is null
// or points to `error_len` writable bytes.
enum StStatus st_controller_new(const char *scenario,
                                struct StController **out,
                                char *error,
                                size_t error_len);

// One sample: the torque `*u` (N·m) for the reference `r` (rad) with its derivatives and the
// measured motor angle `theta`, rate `theta_dot` and link angle `phi`. Advances the
// controller by one sample period. Allocates nothing.
//
// A sample with a non-finite input, or whose update diverges, is refused with
// `ST_STATUS_REFUSED`: the state is left as it was and `*u` is not written, so the next good
// sample continues as if the bad one had never come (`st_controller_error` says why).
//
// # Safety
//
// `c` is a live controller (or null: `ST_STATUS_NULL`); `u` points to a writable double (or is
// null: `ST_STATUS_NULL`).
enum StStatus st_controller_step(struct StController *c,
                                 double r,
                                 double r_dot,
                                 double r_ddot,
                                 double theta,
                                 double theta_dot,
                                 double phi,
                                 double *u);

// Why the last `st_controller_step` was refused, as one line in `error` (`error_len` bytes,
// NUL-terminated, cut to fit), e.g. `theta: must be a finite number, got NaN; the sample is
// refused and the controller's state is unchanged`; the empty string if the last step was
// not refused.
//
// # Safety
//
// `c` is a live controller (or null: `ST_STATUS_NULL`); `error` is null or points to
// `error_len` writable bytes.
enum StStatus st_controller_error(struct StController *c, char *error, size_t error_len);

// The controller's last output and state.
//
// # Safety
//
// `c` is a live controller; `state` points to a writable `StState` (either null: `ST_STATUS_NULL`).
enum StStatus st_controller_state(struct StController *c, struct StState *state);

// Copies the network's weights, widths and centers (on `e`, then on `e_dot`) into the
// arrays given (each null, or of `neurons` doubles, `StState.neurons`). `ST_STATUS_INVALID` if the
// controller has no network or `neurons` is not its size.
//
// # Safety
//
// `c` is a live controller; each array is null or points to `neurons` writable doubles.
enum StStatus st_controller_network(struct StController *c,
                                    size_t neurons,
                                    double *weights,
                                    double *widths,
                                    double *centers_e,
                                    double *centers_e_dot);

// Back to the state at `t = 0`.
//
// # Safety
//
// `c` is a live controller (or null: `ST_STATUS_NULL`).
enum StStatus st_controller_reset(struct StController *c);

// Frees a controller (null is ignored).
//
// # Safety
//
// `c` is null or a live controller, not used again after this call.
void st_controller_free(struct StController *c);

// The library's version, a static NUL-terminated string.
const char *st_version(void);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* SUPERTWIST_H */
