//! The airframe: mass, inertia, motor layout and drag of an X quadrotor (ArduPilot's `SIM_Frame`).

use nalgebra::Vector3;

/// Gravitational acceleration, m/s², pointing down (−z in ENU).
pub const GRAVITY_MPS2: f32 = 9.81;

/// Physical parameters of a quadrotor in X layout.
///
/// Motors are numbered as in ArduCopter's QUAD/X frame: 1 front-right (spins CCW), 2 back-left (CCW),
/// 3 front-left (CW), 4 back-right (CW). Index `i` of every `[f32; 4]` is motor `i + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameParams {
    /// Take-off mass, kg (typical 250-class: 1.0).
    pub mass_kg: f32,
    /// Distance from the body centre to each motor axis, m (250-class: 0.125, i.e. 250 mm diagonal).
    pub arm_length_m: f32,
    /// Principal moments of inertia about body x (roll), y (pitch), z (yaw), kg·m².
    pub inertia_kgm2: Vector3<f32>,
    /// First-order lag from commanded to produced motor thrust, s (small brushless motors: 0.02).
    pub motor_time_constant_s: f32,
    /// Largest thrust one motor produces, N.
    pub max_thrust_per_motor_n: f32,
    /// Rotor-drag yaw torque per newton of thrust, m (typical 0.01–0.02).
    pub yaw_torque_per_thrust_m: f32,
    /// Linear aerodynamic drag on the world velocity, N per m/s.
    pub linear_drag_n_per_mps: f32,
    /// Angular drag on the body rates, N·m per rad/s.
    pub angular_drag_nm_per_rps: f32,
    /// Height of the body centre above the floor when resting on the landing gear, m.
    pub gear_height_m: f32,
    /// Coulomb friction coefficient between the landing gear and the floor (dimensionless).
    pub ground_friction: f32,
}

impl Default for FrameParams {
    /// A ~1 kg 250-class X quad with 5.45 N motors: it hovers at 45% of full thrust.
    fn default() -> Self {
        Self {
            mass_kg: 1.0,
            arm_length_m: 0.125,
            inertia_kgm2: Vector3::new(0.005, 0.005, 0.009),
            motor_time_constant_s: 0.02,
            max_thrust_per_motor_n: 5.45,
            yaw_torque_per_thrust_m: 0.016,
            linear_drag_n_per_mps: 0.2,
            angular_drag_nm_per_rps: 0.002,
            gear_height_m: 0.1,
            ground_friction: 0.6,
        }
    }
}

impl FrameParams {
    /// Weight, N.
    pub fn weight_n(&self) -> f32 {
        self.mass_kg * GRAVITY_MPS2
    }

    /// Thrust each motor gives in a level hover, N.
    pub fn hover_thrust_per_motor_n(&self) -> f32 {
        self.weight_n() / 4.0
    }

    /// Fraction of full thrust needed to hover (0.45 for the default frame).
    pub fn hover_throttle(&self) -> f32 {
        self.hover_thrust_per_motor_n() / self.max_thrust_per_motor_n
    }

    /// Motor positions in the body FLU frame (x forward, y left), m, in motor order.
    pub fn motor_positions_m(&self) -> [[f32; 2]; 4] {
        let d = self.arm_length_m * std::f32::consts::FRAC_1_SQRT_2;
        [[d, -d], [-d, d], [d, d], [-d, -d]]
    }
}

/// Sign of each motor's reaction yaw torque about body +z (CCW positive): a propeller spinning
/// clockwise seen from above pushes the body counter-clockwise.
pub const MOTOR_YAW_SIGN: [f32; 4] = [-1.0, -1.0, 1.0, 1.0];
