#include "ccge_sim/quadx.hpp"

#include <ode/ode.h>

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace ccge::sim {

static_assert(sizeof(dReal) == sizeof(double), "the model expects ODE built with dDOUBLE");

namespace {

// dInitODE2 once per process; ODE's per-thread data on each thread that builds a vehicle.
void ensure_ode_initialized() {
  static const bool initialized = [] {
    dInitODE2(0);
    return true;
  }();
  (void)initialized;
  dAllocateODEDataForThread(dAllocateMaskAll);
}

bool finite3(const std::array<double, 3>& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

bool finite3(const dReal* v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// Quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll).
std::array<double, 4> quaternion_from_euler(const std::array<double, 3>& e) {
  const double cr = std::cos(0.5 * e[0]), sr = std::sin(0.5 * e[0]);
  const double cp = std::cos(0.5 * e[1]), sp = std::sin(0.5 * e[1]);
  const double cy = std::cos(0.5 * e[2]), sy = std::sin(0.5 * e[2]);
  return {cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
          cr * cp * sy - sr * sp * cy};
}

// Row-major rotation matrix of a unit quaternion (w, x, y, z).
std::array<double, 9> rotation_from_quaternion(const std::array<double, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

}  // namespace

double QuadXParams::max_rpm() const { return std::sqrt(total_thrust / (4.0 * kf)); }

double QuadXParams::hover_throttle() const { return std::sqrt(mass * gravity / total_thrust); }

const char* to_string(ResetStatus status) {
  switch (status) {
    case ResetStatus::kOk: return "ok";
    case ResetStatus::kNonFiniteStart: return "start state has a NaN or infinite component";
    case ResetStatus::kStartBelowGround:
      return "start position is below the ground (z < half the box height)";
    case ResetStatus::kInvalidParameters: return "invalid randomisation (see validate())";
  }
  return "unknown reset status";
}

const char* validate(const QuadXParams& p) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!positive(p.mass)) return "mass must be finite and > 0";
  for (double i : p.inertia)
    if (!positive(i)) return "inertia must be finite and > 0";
  for (double b : p.box)
    if (!positive(b)) return "box dimensions must be finite and > 0";
  if (!positive(p.arm)) return "arm must be finite and > 0";
  if (!positive(p.total_thrust)) return "total_thrust must be finite and > 0";
  if (!positive(p.kf)) return "kf must be finite and > 0";
  if (!non_negative(p.kq)) return "kq must be finite and >= 0";
  if (!(std::isfinite(p.motor_tau) && p.motor_tau >= QuadX::kPhysicsDt))
    return "motor_tau must be finite and >= the physics step (1/240 s)";
  if (!non_negative(p.motor_noise)) return "motor_noise must be finite and >= 0";
  if (!non_negative(p.linear_drag)) return "linear_drag must be finite and >= 0";
  if (!non_negative(p.angular_drag)) return "angular_drag must be finite and >= 0";
  if (!non_negative(p.gravity)) return "gravity must be finite and >= 0";
  if (!non_negative(p.ground_friction)) return "ground_friction must be finite and >= 0";
  return nullptr;
}

const char* validate(const QuadXRandomization& r) {
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!non_negative(r.position)) return "randomization.position must be finite and >= 0";
  if (!non_negative(r.euler)) return "randomization.euler must be finite and >= 0";
  if (!non_negative(r.linear_velocity))
    return "randomization.linear_velocity must be finite and >= 0";
  if (!non_negative(r.angular_velocity))
    return "randomization.angular_velocity must be finite and >= 0";
  if (!(non_negative(r.mass_fraction) && r.mass_fraction < 0.9))
    return "randomization.mass_fraction must be in [0, 0.9)";
  if (!(non_negative(r.motor_fraction) && r.motor_fraction < 0.9))
    return "randomization.motor_fraction must be in [0, 0.9)";
  if (!non_negative(r.wind_force)) return "randomization.wind_force must be finite and >= 0";
  return nullptr;
}

const char* validate(const QuadXShift& s) {
  // One message per field, formatted once from the field list (names, ranges and units).
  struct Message {
    const char* name;
    std::string text;
  };
  static const std::vector<Message> messages = [] {
    std::vector<Message> m;
    QuadXShift defaults;
    for_each_field(defaults, [&m](const auto& field) {
      char buf[256];
      std::snprintf(buf, sizeof buf, "shift.%s must be in %c%g, %g%c: %s", field.name,
                    field.min_open ? '(' : '[', static_cast<double>(field.min),
                    static_cast<double>(field.max), field.max_open ? ')' : ']', field.help);
      m.push_back({field.name, buf});
    });
    return m;
  }();
  const char* bad = first_invalid_field(s);
  if (bad == nullptr) return nullptr;
  for (const Message& m : messages)
    if (m.name == bad) return m.text.c_str();
  return "shift: a field is out of range";
}

const char* validate(const QuadXStartState& s, const QuadXParams& p) {
  if (!(finite3(s.position) && finite3(s.euler) && finite3(s.linear_velocity) &&
        finite3(s.angular_velocity)))
    return to_string(ResetStatus::kNonFiniteStart);
  if (s.position[2] < 0.5 * p.box[2]) return to_string(ResetStatus::kStartBelowGround);
  return nullptr;
}

QuadX::QuadX(const QuadXParams& params) : params_(params) {
  if (const char* error = validate(params_)) throw std::invalid_argument(error);
  ensure_ode_initialized();
  world_ = dWorldCreate();
  dWorldSetGravity(world_, 0.0, 0.0, -params_.gravity);
  space_ = dSimpleSpaceCreate(nullptr);
  ground_ = dCreatePlane(space_, 0.0, 0.0, 1.0, 0.0);
  body_ = dBodyCreate(world_);
  box_ = dCreateBox(space_, params_.box[0], params_.box[1], params_.box[2]);
  dGeomSetBody(box_, body_);
  contact_group_ = dJointGroupCreate(0);
  const ResetStatus status = reset(QuadXStartState{});
  (void)status;  // the default start is valid
}

QuadX::~QuadX() {
  dJointGroupDestroy(contact_group_);
  dGeomDestroy(box_);
  dBodyDestroy(body_);
  dGeomDestroy(ground_);
  dSpaceDestroy(space_);
  dWorldDestroy(world_);
}

ResetStatus QuadX::reset(const QuadXStartState& start) {
  Rng unused(0);
  return reset(start, QuadXRandomization{}, unused);
}

ResetStatus QuadX::reset(const QuadXStartState& nominal, const QuadXRandomization& r, Rng& rng) {
  return reset(nominal, r, QuadXShift{}, rng);
}

ResetStatus QuadX::reset(const QuadXStartState& nominal, const QuadXRandomization& r,
                         const QuadXShift& shift, Rng& rng) {
  if (validate(r) != nullptr || validate(shift) != nullptr) return ResetStatus::kInvalidParameters;
  if (!(finite3(nominal.position) && finite3(nominal.euler) && finite3(nominal.linear_velocity) &&
        finite3(nominal.angular_velocity)))
    return ResetStatus::kNonFiniteStart;

  // A fixed number of draws in a fixed order, whatever the widths: the stream stays aligned.
  auto jitter = [&rng](double half_width) {
    return half_width * static_cast<double>(rng.uniform(-1.0f, 1.0f));
  };
  QuadXStartState s = nominal;
  for (int i = 0; i < 3; ++i) s.position[i] += jitter(r.position);
  for (int i = 0; i < 3; ++i) s.euler[i] += jitter(r.euler);
  for (int i = 0; i < 3; ++i) s.linear_velocity[i] += jitter(r.linear_velocity);
  for (int i = 0; i < 3; ++i) s.angular_velocity[i] += jitter(r.angular_velocity);
  const double mass_scale = 1.0 + jitter(r.mass_fraction);
  const double motor_scale = 1.0 + jitter(r.motor_fraction);
  const double wind_x = jitter(r.wind_force);
  const double wind_y = jitter(r.wind_force);
  const std::uint64_t noise_seed =
      (static_cast<std::uint64_t>(rng.next_u32()) << 32) | rng.next_u32();
  if (s.position[2] < 0.5 * params_.box[2]) return ResetStatus::kStartBelowGround;

  // The shift's multipliers are 1 when off: x * 1.0 is x, bit for bit.
  mass_ = params_.mass * mass_scale * shift.mass_scale;
  kf_ = params_.kf * motor_scale;
  kq_ = params_.kq * motor_scale;
  max_rpm_ = params_.max_rpm();  // the motor's speed range is fixed; kf, kq scale the rotor
  wind_ = {wind_x, wind_y, 0.0};
  noise_rng_.seed(noise_seed);

  shift_ = shift;
  // Per rotor, so that the force and torque expressions are those without a shift (and the
  // compiler contracts them into the same FMAs where it does).
  rotor_kf_.fill(kf_);
  rotor_kq_.fill(kq_);
  rotor_kf_[static_cast<std::size_t>(shift.weak_motor)] *= shift.weak_motor_thrust_scale;
  rotor_kq_[static_cast<std::size_t>(shift.weak_motor)] *= shift.weak_motor_thrust_scale;
  steady_air_ = {shift.wind_speed * std::cos(shift.wind_direction),
                 shift.wind_speed * std::sin(shift.wind_direction)};
  gust_rng_.seed(noise_seed ^ 0x6775737473747265ULL);  // a stream apart from the motor noise
  gust_ = {0.0, 0.0};
  gust_decay_ = gust_kick_ = 0.0;
  if (shift.gust_std > 0.0) {
    gust_decay_ = std::exp(-kPhysicsDt / shift.gust_time_constant);
    gust_kick_ =
        shift.gust_std * std::sqrt(-std::expm1(-2.0 * kPhysicsDt / shift.gust_time_constant));
    for (double& g : gust_) g = shift.gust_std * static_cast<double>(gust_rng_.normal());
  }
  air_ = {steady_air_[0] + gust_[0], steady_air_[1] + gust_[1], 0.0};

  dMass m;
  dMassSetParameters(&m, mass_, 0.0, 0.0, 0.0,
                     params_.inertia[0] * mass_scale * shift.inertia_scale,
                     params_.inertia[1] * mass_scale * shift.inertia_scale,
                     params_.inertia[2] * mass_scale * shift.inertia_scale, 0.0, 0.0, 0.0);
  dBodySetMass(body_, &m);

  const std::array<double, 4> q = quaternion_from_euler(s.euler);
  const std::array<double, 9> R = rotation_from_quaternion(q);
  const dQuaternion dq = {q[0], q[1], q[2], q[3]};
  dBodySetPosition(body_, s.position[0], s.position[1], s.position[2]);
  dBodySetQuaternion(body_, dq);
  dBodySetLinearVel(body_, s.linear_velocity[0], s.linear_velocity[1], s.linear_velocity[2]);
  const std::array<double, 3>& wb = s.angular_velocity;
  dBodySetAngularVel(body_, R[0] * wb[0] + R[1] * wb[1] + R[2] * wb[2],
                     R[3] * wb[0] + R[4] * wb[1] + R[5] * wb[2],
                     R[6] * wb[0] + R[7] * wb[1] + R[8] * wb[2]);
  dBodySetForce(body_, 0.0, 0.0, 0.0);
  dBodySetTorque(body_, 0.0, 0.0, 0.0);
  dBodyEnable(body_);
  dJointGroupEmpty(contact_group_);

  controller_.reset();
  throttle_.fill(0.0);
  pwm_.fill(0.0);
  time_ = 0.0;
  contacts_ = 0;
  ever_contacted_ = false;
  diverged_ = false;
  refresh_state();
  return ResetStatus::kOk;
}

void QuadX::set_pwm(const std::array<double, 4>& pwm) {
  for (int i = 0; i < 4; ++i) {
    const double v = std::isfinite(pwm[i]) ? pwm[i] : 0.0;
    pwm_[i] = v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v);
  }
}

void QuadX::set_steady_motors(const std::array<double, 4>& throttle) {
  set_pwm(throttle);
  throttle_ = pwm_;
}

void QuadX::control_step(const control::QuadXSetpoint& setpoint) {
  if (diverged_) return;
  const std::array<float, 3> rates = {static_cast<float>(state_.angular_velocity[0]),
                                      static_cast<float>(state_.angular_velocity[1]),
                                      static_cast<float>(state_.angular_velocity[2])};
  const std::array<float, 4> pwm = controller_.step(setpoint, rates);
  for (int i = 0; i < 4; ++i) pwm_[i] = static_cast<double>(pwm[i]);
  for (int k = 0; k < kPhysicsStepsPerControl; ++k) physics_step();
}

void QuadX::physics_step() {
  if (diverged_) return;
  if (!body_finite()) {  // never integrate a non-finite state
    diverged_ = true;
    return;
  }
  const double alpha = kPhysicsDt / params_.motor_tau;
  for (int i = 0; i < 4; ++i) {
    double thr = throttle_[i] + alpha * (pwm_[i] - throttle_[i]);
    if (params_.motor_noise > 0.0)
      thr += static_cast<double>(noise_rng_.normal()) * thr * params_.motor_noise;
    throttle_[i] = thr < 0.0 ? 0.0 : (thr > 1.0 ? 1.0 : thr);
  }
  if (shift_.gust_std > 0.0) {
    for (int i = 0; i < 2; ++i) {
      gust_[i] = gust_[i] * gust_decay_ + gust_kick_ * static_cast<double>(gust_rng_.normal());
      air_[i] = steady_air_[i] + gust_[i];
    }
  }
  apply_forces();
  collide();
  dWorldStep(world_, kPhysicsDt);
  dJointGroupEmpty(contact_group_);
  time_ += kPhysicsDt;
  refresh_state();
  if (!body_finite()) diverged_ = true;
}

void QuadX::apply_forces() {
  double yaw_torque = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double rpm = throttle_[i] * max_rpm_;
    const double rpm2 = rpm * rpm;
    dBodyAddRelForceAtRelPos(body_, 0.0, 0.0, rotor_kf_[i] * rpm2, kRotorX[i] * params_.arm,
                             kRotorY[i] * params_.arm, 0.0);
    yaw_torque += kRotorTorqueSign[i] * rotor_kq_[i] * rpm2;
  }
  dBodyAddRelTorque(body_, 0.0, 0.0, yaw_torque);

  // Quadratic drag, opposing the motion relative to the air on each body axis: -c v |v|, with
  // v the body-frame velocity minus the air's (R^T air; the air is still without a shift).
  std::array<double, 3> v = state_.linear_velocity;
  if (shift_.has_air()) {
    const std::array<double, 9>& R = state_.rotation;
    for (int i = 0; i < 3; ++i) v[i] -= R[i] * air_[0] + R[3 + i] * air_[1] + R[6 + i] * air_[2];
  }
  dBodyAddRelForce(body_, -params_.linear_drag * v[0] * std::fabs(v[0]),
                   -params_.linear_drag * v[1] * std::fabs(v[1]),
                   -params_.linear_drag * v[2] * std::fabs(v[2]));
  if (contacts_ == 0) {
    const std::array<double, 3>& w = state_.angular_velocity;
    dBodyAddRelTorque(body_, -params_.angular_drag * w[0] * std::fabs(w[0]),
                      -params_.angular_drag * w[1] * std::fabs(w[1]),
                      -params_.angular_drag * w[2] * std::fabs(w[2]));
  }
  if (wind_[0] != 0.0 || wind_[1] != 0.0) dBodyAddForce(body_, wind_[0], wind_[1], 0.0);
}

void QuadX::collide() {
  dContactGeom geoms[kMaxContacts];
  const int n = dCollide(box_, ground_, kMaxContacts, geoms, sizeof(dContactGeom));
  for (int i = 0; i < n; ++i) {
    dContact contact{};
    contact.surface.mode = dContactApprox1;
    contact.surface.mu = params_.ground_friction;
    contact.geom = geoms[i];
    const dJointID joint = dJointCreateContact(world_, contact_group_, &contact);
    dJointAttach(joint, body_, nullptr);
  }
  contacts_ = n;
  if (n > 0) ever_contacted_ = true;
}

void QuadX::refresh_state() {
  const dReal* p = dBodyGetPosition(body_);
  const dReal* q = dBodyGetQuaternion(body_);
  const dReal* v = dBodyGetLinearVel(body_);
  const dReal* w = dBodyGetAngularVel(body_);
  state_.position = {p[0], p[1], p[2]};
  state_.quaternion = {q[0], q[1], q[2], q[3]};
  const std::array<double, 9> R = rotation_from_quaternion(state_.quaternion);
  state_.rotation = R;
  // Body frame = R^T world.
  for (int i = 0; i < 3; ++i) {
    state_.linear_velocity[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
    state_.angular_velocity[i] = R[i] * w[0] + R[3 + i] * w[1] + R[6 + i] * w[2];
  }
  double sin_pitch = -R[6];
  sin_pitch = sin_pitch > 1.0 ? 1.0 : (sin_pitch < -1.0 ? -1.0 : sin_pitch);
  state_.euler = {std::atan2(R[7], R[8]), std::asin(sin_pitch), std::atan2(R[3], R[0])};
}

bool QuadX::body_finite() const {
  const dReal* q = dBodyGetQuaternion(body_);
  return finite3(dBodyGetPosition(body_)) && finite3(dBodyGetLinearVel(body_)) &&
         finite3(dBodyGetAngularVel(body_)) && std::isfinite(q[0]) && finite3(q + 1);
}

std::array<double, 3> QuadX::world_linear_velocity() const {
  const dReal* v = dBodyGetLinearVel(body_);
  return {v[0], v[1], v[2]};
}

void QuadX::inject_linear_velocity_for_testing(const std::array<double, 3>& v) {
  dBodySetLinearVel(body_, v[0], v[1], v[2]);
}

}  // namespace ccge::sim
