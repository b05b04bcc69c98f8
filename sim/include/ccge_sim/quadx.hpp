// QuadX (PyFlyt cf2x) rigid-body dynamics on ODE, with the vehicle's own mode-0 rate controller.
// Parameters and forms: ../shared/reference/quadx-and-ccge.md 1-2, described in docs/sim.md.
//
//   physics 240 Hz: motor lag thr += (dt/tau)(pwm - thr) (+ optional zero-mean noise),
//                   thrust kf rpm^2 along body z at each rotor, reaction torque +-kq rpm^2,
//                   quadratic drag, gravity, ground contacts (ODE box vs plane)
//   control 120 Hz: QuadXRateController (core) -> pwm, held for 2 physics steps
//
// One QuadX object owns its ODE world, space, ground plane, body, box geom and contact joint
// group, created once. reset() and the step functions allocate nothing. Randomness (start
// state, mass, motor constants, wind, motor noise, gusts) comes from a ccge::Rng passed to
// reset(), so a run is reproducible from its seed. A QuadXShift (wind, gusts, mass and inertia
// scale, a weak motor) changes the vehicle for evaluation under conditions it never trained on.
// ODE's per-thread data is allocated by the constructor for the calling thread: build and step a
// QuadX on the same thread (one vehicle per thread).
#pragma once

#include <array>
#include <cstdint>
#include <type_traits>

#include "ccge/control/quadx_rate_controller.hpp"
#include "ccge/fields.hpp"
#include "ccge/rng.hpp"

// ODE's opaque handle types (ode/common.h), declared here so that users need not include ODE.
struct dxWorld;
struct dxSpace;
struct dxBody;
struct dxGeom;
struct dxJointGroup;

namespace ccge::sim {

// Vehicle constants (cf2x, reference section 1). Double precision, as ODE's Debian build.
struct QuadXParams {
  double mass = 0.027;                                     // kg
  std::array<double, 3> inertia{1.4e-5, 1.4e-5, 2.17e-5};  // kg m^2, diagonal
  std::array<double, 3> box{0.09, 0.09, 0.02};             // collision box (m)
  double arm = 0.028;                                      // rotors at (+-arm, +-arm, 0)
  double total_thrust = 2.0;                               // N, all four at full throttle
  double kf = 3.16e-10;                                    // N / rpm^2
  double kq = 7.94e-12;                                    // N m / rpm^2
  double motor_tau = 0.01;                                 // s
  double motor_noise = 0.0;                       // relative std of throttle noise (PyFlyt 0.02)
  double linear_drag = 0.5 * 1.225 * 3.0 * 4e-4;  // N / (m/s)^2 per body axis
  double angular_drag = 1e-4;                     // N m / (rad/s)^2 per body axis
  double gravity = 9.81;                          // m/s^2
  double ground_friction = 0.5;                   // Coulomb mu of ground contacts

  double max_rpm() const;         // sqrt(total_thrust / (4 kf))
  double hover_throttle() const;  // sqrt(m g / total_thrust): ~0.364 for cf2x
};

// Rotor geometry: m0 (+x,-y), m1 (-x,+y), m2 (+x,+y), m3 (-x,-y); reaction signs [-,-,+,+].
inline constexpr double kRotorX[4] = {1.0, -1.0, 1.0, -1.0};
inline constexpr double kRotorY[4] = {-1.0, 1.0, 1.0, -1.0};
inline constexpr double kRotorTorqueSign[4] = {-1.0, -1.0, 1.0, 1.0};

// A start state: world position, Euler roll/pitch/yaw (rad, R = Rz(yaw) Ry(pitch) Rx(roll)),
// world linear velocity, body angular velocity.
struct QuadXStartState {
  std::array<double, 3> position{0.0, 0.0, 1.0};
  std::array<double, 3> euler{};
  std::array<double, 3> linear_velocity{};
  std::array<double, 3> angular_velocity{};
};

// Per-episode randomisation, all off (zero) by default. Uniform draws, half-widths given.
struct QuadXRandomization {
  double position = 0.0;          // m, each axis
  double euler = 0.0;             // rad, roll, pitch and yaw
  double linear_velocity = 0.0;   // m/s, each axis
  double angular_velocity = 0.0;  // rad/s, each axis
  double mass_fraction = 0.0;     // mass *= 1 + U(-f, f)
  double motor_fraction = 0.0;    // kf, kq *= 1 + U(-f, f) (one draw for all motors)
  double wind_force = 0.0;        // N, constant horizontal force, each of x, y ~ U(-w, w)
};

// Conditions the policy never trained on, for evaluating it under distribution shift. Every
// field is a physical quantity with its unit; the defaults switch each shift off, and with all
// of them off a run is bit for bit the run without this struct (no draw is taken from the
// episode's stream; the shifts' own random streams are derived from it, see below).
//
// QuadX applies the vehicle's part (wind, gusts, mass, inertia, weak motor); the tasks apply
// sensor noise and the initial-state spread (quadx_tasks.hpp). for_each_field below lists the
// fields with their units and ranges, once.
struct QuadXShift {
  // Steady wind: the air moves horizontally at wind_speed towards wind_direction (rad from
  // world +x towards +y). The vehicle's drag acts on its velocity relative to the air,
  // -c (v - w) |v - w| per body axis, so a vehicle at rest is pushed along the wind and, left
  // to itself, drifts towards the wind's speed.
  double wind_speed = 0.0;      // m/s, >= 0
  double wind_direction = 0.0;  // rad
  // Gusts: a first-order Gauss-Markov (Ornstein-Uhlenbeck) velocity added to the wind on each
  // horizontal world axis, independently: g <- g e^(-dt/tau) + std sqrt(1 - e^(-2 dt/tau)) n,
  // n ~ N(0, 1), every physics step; g starts at a stationary draw N(0, std^2). Stationary
  // standard deviation gust_std per axis, correlation time gust_time_constant.
  double gust_std = 0.0;            // m/s, >= 0 (0: no gusts)
  double gust_time_constant = 1.0;  // s, >= the physics step (1/240 s)
  // Mass and inertia multipliers (on top of QuadXRandomization::mass_fraction).
  double mass_scale = 1.0;     // in [0.2, 5]
  double inertia_scale = 1.0;  // in [0.2, 5]
  // One weak motor: that rotor's thrust and reaction torque are scaled (a damaged propeller
  // at the same speed).
  int weak_motor = 0;                    // 0..3 (kRotorX/Y order)
  double weak_motor_thrust_scale = 1.0;  // in (0, 1]; 1: no weak motor
  // Sensor noise on what the task returns (not on the state, the reward or the termination):
  // Gaussian, zero mean, these standard deviations, independent per component and step.
  double noise_angular_velocity = 0.0;  // rad/s, the body rates
  double noise_euler = 0.0;             // rad, roll, pitch, yaw
  double noise_linear_velocity = 0.0;   // m/s, the body-frame velocity
  double noise_position = 0.0;          // m, the position and every target delta
  // A wider initial-state spread: uniform half-widths added to the task's randomisation.
  double spread_position = 0.0;          // m, each axis
  double spread_euler = 0.0;             // rad, roll, pitch and yaw
  double spread_linear_velocity = 0.0;   // m/s, each axis
  double spread_angular_velocity = 0.0;  // rad/s, each axis

  bool has_air() const { return wind_speed > 0.0 || gust_std > 0.0; }
  bool has_sensor_noise() const {
    return noise_angular_velocity > 0.0 || noise_euler > 0.0 || noise_linear_velocity > 0.0 ||
           noise_position > 0.0;
  }
  bool has_spread() const {
    return spread_position > 0.0 || spread_euler > 0.0 || spread_linear_velocity > 0.0 ||
           spread_angular_velocity > 0.0;
  }
};

// The fields of QuadXShift (ccge/fields.hpp), with their units and valid ranges: validate()
// and the command line follow from this list.
template <typename S, typename F>
requires std::is_same_v<std::remove_const_t<S>, QuadXShift>
constexpr void for_each_field(S& s, F&& f) {
  using Real = FieldRef<S, double>;
  f(Number<Real>{"wind_speed", "steady wind speed, m/s", s.wind_speed, 0.0, 50.0});
  f(Number<Real>{"wind_direction", "direction the wind blows towards, rad from world +x to +y",
                 s.wind_direction, -6.2832, 6.2832});
  f(Number<Real>{"gust_std", "gusts' stationary std per horizontal axis, m/s", s.gust_std, 0.0,
                 50.0});
  f(Number<Real>{"gust_time_constant", "gusts' correlation time, s", s.gust_time_constant,
                 1.0 / 240.0, 1000.0});
  f(Number<Real>{"mass_scale", "mass multiplier", s.mass_scale, 0.2, 5.0});
  f(Number<Real>{"inertia_scale", "inertia multiplier", s.inertia_scale, 0.2, 5.0});
  f(Number<FieldRef<S, int>>{"weak_motor", "the weak motor's index (m0..m3)", s.weak_motor, 0, 3});
  f(Number<Real>{"weak_motor_thrust_scale", "the weak motor's thrust multiplier (1: none)",
                 s.weak_motor_thrust_scale, 0.0, 1.0, true, false});
  f(Number<Real>{"noise_angular_velocity", "sensor noise std on the body rates, rad/s",
                 s.noise_angular_velocity, 0.0, 100.0});
  f(Number<Real>{"noise_euler", "sensor noise std on roll, pitch, yaw, rad", s.noise_euler, 0.0,
                 10.0});
  f(Number<Real>{"noise_linear_velocity", "sensor noise std on the body velocity, m/s",
                 s.noise_linear_velocity, 0.0, 100.0});
  f(Number<Real>{"noise_position", "sensor noise std on position and target deltas, m",
                 s.noise_position, 0.0, 100.0});
  f(Number<Real>{"spread_position", "extra start position half-width per axis, m",
                 s.spread_position, 0.0, 100.0});
  f(Number<Real>{"spread_euler", "extra start attitude half-width, rad", s.spread_euler, 0.0,
                 3.1416});
  f(Number<Real>{"spread_linear_velocity", "extra start velocity half-width per axis, m/s",
                 s.spread_linear_velocity, 0.0, 100.0});
  f(Number<Real>{"spread_angular_velocity", "extra start body-rate half-width per axis, rad/s",
                 s.spread_angular_velocity, 0.0, 100.0});
}

// The vehicle state as the tasks observe it (PyFlyt's state vector order).
struct QuadXState {
  std::array<double, 3> angular_velocity{};  // body frame
  std::array<double, 3> euler{};             // roll, pitch, yaw
  std::array<double, 3> linear_velocity{};   // body frame
  std::array<double, 3> position{};          // world frame
  std::array<double, 4> quaternion{};        // w, x, y, z (world from body)
  std::array<double, 9> rotation{};          // row-major world-from-body rotation matrix
};

enum class ResetStatus : std::uint8_t {
  kOk = 0,
  kNonFiniteStart,     // a start state component is NaN or infinite
  kStartBelowGround,   // start position intersects the ground (z < half the box height)
  kInvalidParameters,  // QuadXRandomization out of range (see validate())
};

const char* to_string(ResetStatus status);

// Return nullptr when usable, otherwise a message naming the bad field.
const char* validate(const QuadXParams& params);
const char* validate(const QuadXRandomization& randomization);
// "shift.<field> must be in [lo, hi]: <what, unit>" for the first field outside its range.
const char* validate(const QuadXShift& shift);
const char* validate(const QuadXStartState& start,
                     const QuadXParams& params);  // finite, above ground

class QuadX {
 public:
  static constexpr double kPhysicsDt = 1.0 / 240.0;
  static constexpr int kPhysicsStepsPerControl = 2;  // controller at 120 Hz
  static constexpr int kMaxContacts = 4;

  // Throws std::invalid_argument when validate(params) fails (construction only).
  explicit QuadX(const QuadXParams& params = {});
  ~QuadX();
  QuadX(const QuadX&) = delete;
  QuadX& operator=(const QuadX&) = delete;

  // Puts the vehicle at `start` (plus randomisation drawn from rng), at rest motors (throttle 0),
  // controller reset. On error nothing changes and the status says why.
  ResetStatus reset(const QuadXStartState& start, const QuadXRandomization& randomization,
                    Rng& rng);
  // The same with the vehicle's part of a distribution shift (validated: kInvalidParameters).
  // The gust stream is seeded from the motor-noise seed the reset draws anyway, so the
  // episode's stream sees the same draws with or without a shift.
  ResetStatus reset(const QuadXStartState& start, const QuadXRandomization& randomization,
                    const QuadXShift& shift, Rng& rng);
  ResetStatus reset(const QuadXStartState& start);  // no randomisation, no noise draws

  // One controller step (120 Hz): rate controller on the set-point, then 2 physics steps.
  // The set-point must be finite (the tasks pass it through control::to_setpoint()).
  void control_step(const control::QuadXSetpoint& setpoint);

  // One physics step (240 Hz) with the motor PWM held from the last control step.
  void physics_step();

  // Direct motor commands for tests: pwm in [0, 1] per motor, held until the next control step.
  void set_pwm(const std::array<double, 4>& pwm);
  // Tests: motors already settled at `throttle` (throttle state = pwm = throttle, in [0, 1]).
  void set_steady_motors(const std::array<double, 4>& throttle);

  const QuadXState& state() const { return state_; }
  const std::array<double, 4>& throttles() const { return throttle_; }
  const std::array<double, 4>& pwm() const { return pwm_; }
  int contact_count() const { return contacts_; }  // ground contacts in the last physics step
  bool ever_contacted() const { return ever_contacted_; }  // any contact since reset
  bool diverged() const { return diverged_; }              // non-finite state seen since reset
  double time() const { return time_; }                    // simulated seconds since reset
  double mass() const { return mass_; }                    // this episode's mass (randomised)
  std::array<double, 3> wind() const { return wind_; }     // the randomisation's wind force (N)
  // The air's world-frame velocity now (steady wind plus gust, m/s; zero without a shift).
  std::array<double, 3> air_velocity() const { return air_; }
  const QuadXShift& shift() const { return shift_; }
  const QuadXParams& params() const { return params_; }

  // World-frame linear velocity and body angular velocity (tests).
  std::array<double, 3> world_linear_velocity() const;
  std::array<double, 3> body_angular_velocity() const { return state_.angular_velocity; }

  // Fault injection for tests: overwrite the body's linear velocity without checks. A non-finite
  // value makes the next step report divergence; it is never handed to ODE's integrator.
  void inject_linear_velocity_for_testing(const std::array<double, 3>& v);

 private:
  void apply_forces();
  void collide();
  void refresh_state();
  bool body_finite() const;

  QuadXParams params_;
  dxWorld* world_ = nullptr;
  dxSpace* space_ = nullptr;
  dxGeom* ground_ = nullptr;
  dxBody* body_ = nullptr;
  dxGeom* box_ = nullptr;
  dxJointGroup* contact_group_ = nullptr;

  control::QuadXRateController controller_;
  Rng noise_rng_;  // motor noise stream, reseeded from the reset's rng
  Rng gust_rng_;   // gust stream, seeded from the same draw
  QuadXShift shift_{};
  std::array<double, 2> steady_air_{};  // the shift's steady wind, world x and y (m/s)
  std::array<double, 2> gust_{};        // the gust's current velocity, world x and y (m/s)
  std::array<double, 3> air_{};         // steady_air_ + gust_, z = 0
  double gust_decay_ = 0.0;             // e^(-dt / tau)
  double gust_kick_ = 0.0;              // std sqrt(1 - e^(-2 dt / tau))
  std::array<double, 4> rotor_kf_{};    // kf_ per rotor (the weak motor's scaled)
  std::array<double, 4> rotor_kq_{};    // kq_ per rotor (the weak motor's scaled)
  QuadXState state_{};
  std::array<double, 4> throttle_{};
  std::array<double, 4> pwm_{};
  std::array<double, 3> wind_{};
  double mass_ = 0.0;
  double kf_ = 0.0;
  double kq_ = 0.0;
  double max_rpm_ = 0.0;
  double time_ = 0.0;
  int contacts_ = 0;
  bool ever_contacted_ = false;
  bool diverged_ = false;
};

}  // namespace ccge::sim
