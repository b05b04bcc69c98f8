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
// state, mass, motor constants, wind, motor noise) comes from a ccge::Rng passed to reset(),
// so a run is reproducible from its seed. ODE's per-thread data is allocated by the constructor
// for the calling thread: build and step a QuadX on the same thread (one vehicle per thread).
#pragma once

#include <array>
#include <cstdint>

#include "ccge/control/quadx_rate_controller.hpp"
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
  std::array<double, 3> wind() const { return wind_; }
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
