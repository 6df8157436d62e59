//! The preallocated workspace that the algorithms write into.

use nalgebra::{DMatrix, Matrix3, Matrix4, Vector3};

use crate::dynamics::{Sym3, M3};
use crate::model::Model;

/// Per-link scratch of the recursive algorithms, kept together so that one
/// link's values share cache lines.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LinkWork {
    /// Rotation of this joint frame in its parent's joint frame at the
    /// current `q` (`E` in `x_parent = E·x + r`).
    pub rot: Matrix3<f64>,
    /// Origin of this joint frame in the parent's joint frame, m.
    pub trans: Vector3<f64>,
    /// Angular velocity, rad/s (this frame's axes).
    pub w: Vector3<f64>,
    /// Linear velocity of the frame origin, m/s.
    pub v: Vector3<f64>,
    /// Angular part of the spatial acceleration, rad/s².
    pub wd: Vector3<f64>,
    /// Linear part of the spatial acceleration, m/s².
    pub a: Vector3<f64>,
    /// Moment part of a spatial force, N·m.
    pub n: Vector3<f64>,
    /// Force part of a spatial force, N.
    pub f: Vector3<f64>,
    /// Articulated-body inertia blocks `[[A, B], [Bᵀ, C]]` (ABA) or the
    /// composite rigid-body inertia (CRBA: `A = Ī`, `B` unused, `C` unused).
    pub ia: Matrix3<f64>,
    pub ib: Matrix3<f64>,
    pub ic: Matrix3<f64>,
    /// Composite mass (CRBA), kg, and first moment, kg·m.
    pub cm: f64,
    pub ch: Vector3<f64>,
    /// Velocity-product acceleration `v × Sq̇` (ABA).
    pub cw: Vector3<f64>,
    pub cv: Vector3<f64>,
    /// `U = Iᴬ S` (ABA).
    pub un: Vector3<f64>,
    pub uf: Vector3<f64>,
    /// `D = Sᵀ Iᴬ S + armature` and `u = τ − Sᵀ pᴬ` (ABA).
    pub d: f64,
    pub u: f64,
    /// Fast path (`dynamics::revolute`): `cos θ`, `sin θ` of the joint
    /// angle, which with the body's `Rx(α)` factor replace `rot`.
    pub c: f64,
    pub s: f64,
    /// Fast path: symmetric blocks `A`, `C` of the articulated inertia
    /// (CRBA: `sa` is the composite `Ī`), the general block `B`, and `1/D`.
    pub sa: Sym3,
    pub sc: Sym3,
    pub bm: M3,
    pub dinv: f64,
}

impl Default for LinkWork {
    fn default() -> Self {
        let z = Vector3::zeros();
        let m = Matrix3::zeros();
        Self {
            rot: Matrix3::identity(),
            trans: z,
            w: z,
            v: z,
            wd: z,
            a: z,
            n: z,
            f: z,
            ia: m,
            ib: m,
            ic: m,
            cm: 0.0,
            ch: z,
            cw: z,
            cv: z,
            un: z,
            uf: z,
            d: 0.0,
            u: 0.0,
            c: 1.0,
            s: 0.0,
            sa: Sym3::default(),
            sc: Sym3::default(),
            bm: [[0.0; 3]; 3],
            dinv: 0.0,
        }
    }
}

/// Workspace and results of the dynamics algorithms for one [`Model`].
///
/// Built once with [`Data::new`]; every buffer is sized then, so the
/// algorithms allocate nothing. Results are read through the accessors (or
/// the references the algorithms return). One `Data` per thread: the model
/// is shared, the workspace is not.
#[derive(Debug, Clone)]
pub struct Data {
    pub(crate) links: Vec<LinkWork>,
    pub(crate) tau: Vec<f64>,
    pub(crate) qdd: Vec<f64>,
    pub(crate) mass: DMatrix<f64>,
    pub(crate) pose: Matrix4<f64>,
    pub(crate) link_poses: Vec<Matrix4<f64>>,
}

impl Data {
    /// A workspace sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            links: vec![LinkWork::default(); n],
            tau: vec![0.0; n],
            qdd: vec![0.0; n],
            mass: DMatrix::zeros(n, n),
            pose: Matrix4::identity(),
            link_poses: vec![Matrix4::identity(); n],
        }
    }

    /// Number of joints this workspace was built for.
    pub fn dof(&self) -> usize {
        self.tau.len()
    }

    /// Last joint-torque result (of [`crate::rnea`], [`crate::gravity`],
    /// [`crate::coriolis`] or [`crate::nonlinear_effects`]), N·m; len `dof`.
    pub fn tau(&self) -> &[f64] {
        &self.tau
    }

    /// Last forward-dynamics result of [`crate::aba`], rad/s²; len `dof`.
    pub fn qdd(&self) -> &[f64] {
        &self.qdd
    }

    /// Last mass matrix of [`crate::crba`], kg·m²; `dof × dof`.
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass
    }

    /// Last tool pose of [`crate::forward_kinematics`] (world ← tool).
    pub fn pose(&self) -> &Matrix4<f64> {
        &self.pose
    }

    /// World poses of the link frames (DH link frames, or a general
    /// joint's child link frame) from the last
    /// [`crate::forward_kinematics`] call; len `dof`. See also
    /// [`Model::frame_pose`] for links and frames by name.
    pub fn link_poses(&self) -> &[Matrix4<f64>] {
        &self.link_poses
    }
}
