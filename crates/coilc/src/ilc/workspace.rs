//! Workspace constraints: COILC's constrained output taken as a point of
//! the arm in the base frame instead of a joint angle (docs/workspace.md).
//!
//! A [`WorkspaceConstraint`] names a point fixed to a frame of the arm (the
//! tip, a link, a URDF frame) and the region of the base frame it must stay
//! in: an intersection of half-spaces (a table top, a wall) or a box kept
//! inside or outside (a keep-out box around a fixture). Its *clearance* is
//! the signed Euclidean distance of the point to the region's boundary, m,
//! positive where allowed; it is 1-Lipschitz in the point, so a bisection
//! on it finds the first crossing exactly as for a joint bound.
//!
//! A [`Workspace`] is a set of constraints resolved against one model's
//! kinematics. Besides the per-sample clearance (forward kinematics of the
//! constrained links only, on the stack: allocation-free) it holds, per
//! constraint and joint, the *reach* `R_j` (m/rad for a revolute joint,
//! m/m for a prismatic one): a configuration-independent bound on how far
//! the point moves per unit of joint `j`'s motion. A rotation by `Δ` about
//! an axis moves a point at distance `r` from it along an arc of length
//! `r·|Δ|`, and `r` is at most the length of the chain from the joint's
//! origin to the point (the sum of the fixed translations in between, which
//! rotations do not change). Moving one joint at a time from `q` to `q'`,
//! `‖p(q') − p(q)‖ ≤ Σ_j R_j·|q'_j − q_j| ≤ ‖R‖₂·‖q' − q‖₂`. This bound —
//! proven, not sampled — maps a joint-space tube (BEA's ε, COILC's μ, a
//! braking distance) into the workspace.

use std::fmt;
use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::joint_transform;
use crate::error::{Error, Result};
use crate::ilc::record::StopReason;
use crate::model::{JointType, Model};

/// Which side of a box a constrained point must stay on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// The point stays inside the box (a work cell).
    Inside,
    /// The point stays outside the box (a keep-out box around a fixture).
    Outside,
}

impl Keep {
    /// `inside` or `outside` (the experiment file's spelling).
    pub fn name(self) -> &'static str {
        match self {
            Keep::Inside => "inside",
            Keep::Outside => "outside",
        }
    }
}

/// One half-space `n̂·p ≤ b` of the base frame, stored with a unit normal
/// (so `b − n̂·p` is the signed distance to its plane, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Halfspace {
    normal: [f64; 3],
    offset_m: f64,
}

impl Halfspace {
    /// The allowed side `normal·p ≤ offset_m` (`normal` any non-zero finite
    /// vector, base frame; `offset_m` in m, finite). Both are divided by
    /// `‖normal‖`, which describes the same set.
    pub fn new(normal: [f64; 3], offset_m: f64) -> Result<Self> {
        let n = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
        if !(n.is_finite() && n > 0.0) || normal.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "normal".into(),
                reason: format!("a half-space needs a finite, non-zero normal, got {normal:?}"),
            });
        }
        if !offset_m.is_finite() {
            return Err(Error::InvalidParameter {
                name: "offset_m".into(),
                reason: format!("a half-space needs a finite offset, got {offset_m}"),
            });
        }
        Ok(Self {
            normal: [normal[0] / n, normal[1] / n, normal[2] / n],
            offset_m: offset_m / n,
        })
    }

    /// The unit normal (base frame).
    pub fn normal(&self) -> [f64; 3] {
        self.normal
    }

    /// The plane's offset along the unit normal, m.
    pub fn offset_m(&self) -> f64 {
        self.offset_m
    }

    /// Signed distance `b − n̂·p` of `p` (m) to the plane, positive on the
    /// allowed side.
    #[inline]
    pub fn clearance(&self, p: &[f64; 3]) -> f64 {
        let n = &self.normal;
        self.offset_m - (n[0] * p[0] + n[1] * p[1] + n[2] * p[2])
    }
}

/// The allowed region of a constrained point, in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// Every half-space holds (their intersection, a convex set).
    Halfspaces(Vec<Halfspace>),
    /// An axis-aligned box `min ≤ p ≤ max` (m), kept inside or outside.
    Box {
        /// Lower corner, m.
        min: [f64; 3],
        /// Upper corner, m.
        max: [f64; 3],
        /// Which side is allowed.
        keep: Keep,
    },
}

impl Region {
    /// Signed distance of `p` (m) to the region's boundary, m: positive
    /// where allowed, zero on the boundary, negative outside.
    /// - half-spaces: `min_i (b_i − n̂_i·p)` (exact for one plane; for
    ///   several, a lower bound of the distance inside and exact on every
    ///   face, so its sign and first zero are the region's);
    /// - box kept inside: `min(p − min, max − p)` over the axes;
    /// - box kept outside: the Euclidean distance to the box outside it,
    ///   minus the depth (distance to the nearest face) inside it.
    ///
    /// Each is 1-Lipschitz in `p`, so a point that moves by `d` changes its
    /// clearance by at most `d`.
    #[inline]
    pub fn clearance(&self, p: &[f64; 3]) -> f64 {
        match self {
            Region::Halfspaces(hs) => {
                let mut c = f64::INFINITY;
                for h in hs {
                    c = nan_min(c, h.clearance(p));
                }
                c
            }
            Region::Box { min, max, keep } => {
                let mut depth = f64::INFINITY;
                let mut out2 = 0.0;
                for a in 0..3 {
                    let lo = p[a] - min[a];
                    let hi = max[a] - p[a];
                    depth = nan_min(depth, nan_min(lo, hi));
                    let o = (-lo).max(-hi).max(0.0);
                    out2 += o * o;
                }
                if p.iter().any(|x| x.is_nan()) {
                    return f64::NAN;
                }
                match keep {
                    Keep::Inside => depth,
                    Keep::Outside if depth > 0.0 => -depth,
                    Keep::Outside => out2.sqrt(),
                }
            }
        }
    }

    fn validate(&self) -> Result<()> {
        match self {
            Region::Halfspaces(hs) if hs.is_empty() => Err(Error::InvalidParameter {
                name: "halfspace".into(),
                reason: "give at least one half-space".into(),
            }),
            Region::Halfspaces(_) => Ok(()),
            Region::Box { min, max, .. } => {
                for a in 0..3 {
                    if !(min[a].is_finite() && max[a].is_finite() && min[a] < max[a]) {
                        return Err(Error::InvalidParameter {
                            name: "box_min_m/box_max_m".into(),
                            reason: format!(
                                "axis {}: the box needs finite corners with min < max, got {} and {}",
                                ["x", "y", "z"][a],
                                min[a],
                                max[a]
                            ),
                        });
                    }
                }
                Ok(())
            }
        }
    }
}

/// NaN-propagating minimum: a NaN clearance must never look safe.
#[inline]
fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// Longest `NAME@FRAME` a [`WorkspaceTag`] holds, bytes.
pub const MAX_TAG_BYTES: usize = 62;

/// The label `NAME@FRAME` of a workspace constraint (e.g. `table@tool0`),
/// stored inline so that [`StopReason`] stays `Copy` and a stop allocates
/// nothing. At most [`MAX_TAG_BYTES`] bytes, checked when the constraint is
/// built.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct WorkspaceTag {
    bytes: [u8; MAX_TAG_BYTES],
    len: u8,
}

impl WorkspaceTag {
    /// `name@frame`, or an error naming the constraint when it is longer
    /// than [`MAX_TAG_BYTES`] or `name` is not a plain identifier
    /// (letters, digits, `_`, `-`, `.`; it may not contain `@`).
    pub fn new(name: &str, frame: &str) -> Result<Self> {
        let ok = !name.is_empty()
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if !ok {
            return Err(Error::InvalidParameter {
                name: format!("workspace '{name}'"),
                reason: "a workspace constraint's name is letters, digits, '_', '-' or '.' \
                         (it names the constraint in stop reasons)"
                    .into(),
            });
        }
        if frame.is_empty() || frame.chars().any(char::is_control) {
            return Err(Error::InvalidParameter {
                name: format!("workspace '{name}'.frame"),
                reason: format!("'{frame}' is not a frame name"),
            });
        }
        let text = format!("{name}@{frame}");
        Self::parse(&text).ok_or_else(|| Error::InvalidParameter {
            name: format!("workspace '{name}'"),
            reason: format!(
                "'{text}' is {} bytes; a stop reason holds at most {MAX_TAG_BYTES}",
                text.len()
            ),
        })
    }

    /// The tag of `text` = `NAME@FRAME` if it fits, else `None`.
    pub(crate) fn parse(text: &str) -> Option<Self> {
        let b = text.as_bytes();
        if b.len() > MAX_TAG_BYTES || !text.contains('@') {
            return None;
        }
        let mut bytes = [0u8; MAX_TAG_BYTES];
        bytes[..b.len()].copy_from_slice(b);
        Some(Self {
            bytes,
            len: b.len() as u8,
        })
    }

    /// `NAME@FRAME`.
    pub fn as_str(&self) -> &str {
        // Built from a &str in `parse`, whole: always valid UTF-8.
        std::str::from_utf8(&self.bytes[..self.len as usize]).unwrap_or("?")
    }

    /// The constraint's name (before `@`).
    pub fn name(&self) -> &str {
        self.as_str().split_once('@').map_or("", |(n, _)| n)
    }

    /// The frame's name (after `@`).
    pub fn frame(&self) -> &str {
        self.as_str().split_once('@').map_or("", |(_, f)| f)
    }
}

impl fmt::Debug for WorkspaceTag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "WorkspaceTag({})", self.as_str())
    }
}

impl fmt::Display for WorkspaceTag {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One workspace constraint as the user states it: a point `point_m` (m)
/// fixed to `frame`, and the region of the base frame it must stay in.
/// Frames are resolved against a model by [`Workspace::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceConstraint {
    tag: WorkspaceTag,
    point_m: [f64; 3],
    region: Region,
}

impl WorkspaceConstraint {
    /// A checked constraint. `name` names it in stop reasons
    /// (`workspace:NAME@FRAME`); `frame` is `tip` (the model's tool frame),
    /// a link name, a named (URDF) frame or `linkN` (the N-th link,
    /// 1-based); `point_m` is an offset in that frame, m (finite).
    pub fn new(name: &str, frame: &str, point_m: [f64; 3], region: Region) -> Result<Self> {
        let tag = WorkspaceTag::new(name, frame)?;
        if point_m.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidParameter {
                name: format!("workspace '{name}'.point_m"),
                reason: format!("the point must be finite, got {point_m:?}"),
            });
        }
        region.validate().map_err(|e| match e {
            Error::InvalidParameter { name: key, reason } => Error::InvalidParameter {
                name: format!("workspace '{name}'.{key}"),
                reason,
            },
            other => other,
        })?;
        Ok(Self {
            tag,
            point_m,
            region,
        })
    }

    /// The constraint's name.
    pub fn name(&self) -> &str {
        self.tag.name()
    }

    /// The frame the point is fixed to, as given.
    pub fn frame(&self) -> &str {
        self.tag.frame()
    }

    /// `NAME@FRAME`, the label stop reasons carry.
    pub fn tag(&self) -> WorkspaceTag {
        self.tag
    }

    /// The point's offset in its frame, m.
    pub fn point_m(&self) -> [f64; 3] {
        self.point_m
    }

    /// The allowed region (base frame).
    pub fn region(&self) -> &Region {
        &self.region
    }
}

/// A constraint resolved against a model: the link whose frame carries the
/// point (`None`: fixed to the world), the point in that link's frame, and
/// the reach per joint.
#[derive(Debug, Clone, PartialEq)]
struct Resolved {
    spec: WorkspaceConstraint,
    /// `Some(i)`: link `i`'s frame; `Some(dof)`: the tool frame; `None`: world.
    link: Option<usize>,
    local: Vector3<f64>,
    reach: Vec<f64>,
    reach_norm: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Inner {
    model: Model,
    items: Vec<Resolved>,
    /// Last link index any constraint needs (`dof` = through the tool).
    last_link: usize,
}

/// A set of workspace constraints resolved against one model's kinematics
/// (cheap to clone: shared). [`Workspace::none`] is the empty set, which
/// every joint-space rule carries.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Workspace {
    inner: Option<Arc<Inner>>,
}

impl Workspace {
    /// The empty set: no workspace constraint.
    pub const fn none() -> Self {
        Self { inner: None }
    }

    /// Resolves `constraints` against `model`: every frame must exist
    /// (the error names the constraint and lists the frames there are),
    /// names must be distinct, and a prismatic joint between a joint and a
    /// constrained point needs position limits (its travel enters the
    /// reach). An empty list gives [`Workspace::none`].
    pub fn new(model: &Model, constraints: Vec<WorkspaceConstraint>) -> Result<Self> {
        if constraints.is_empty() {
            return Ok(Self::none());
        }
        let mut items = Vec::with_capacity(constraints.len());
        for (i, c) in constraints.into_iter().enumerate() {
            if items.iter().any(|r: &Resolved| r.spec.name() == c.name()) {
                return Err(Error::InvalidParameter {
                    name: format!("workspace '{}'", c.name()),
                    reason: format!(
                        "constraint {} repeats a name; names must be distinct",
                        i + 1
                    ),
                });
            }
            items.push(resolve(model, c)?);
        }
        // Walk the chain once per evaluation in link order.
        items.sort_by_key(|r| r.link.map_or(0, |l| l + 1));
        let last_link = items.iter().filter_map(|r| r.link).max().unwrap_or(0);
        Ok(Self {
            inner: Some(Arc::new(Inner {
                model: model.clone(),
                items,
                last_link,
            })),
        })
    }

    /// `true` when there is no constraint.
    pub fn is_empty(&self) -> bool {
        self.inner.is_none()
    }

    /// Number of constraints.
    pub fn len(&self) -> usize {
        self.inner.as_ref().map_or(0, |i| i.items.len())
    }

    /// The model the set was resolved on (`None` when empty).
    pub fn model(&self) -> Option<&Model> {
        self.inner.as_deref().map(|i| &i.model)
    }

    /// Number of joints of the model the set was resolved on (0 when empty).
    pub fn dof(&self) -> usize {
        self.inner.as_ref().map_or(0, |i| i.model.dof())
    }

    /// The constraints, in evaluation order (by link along the chain).
    pub fn constraints(&self) -> impl Iterator<Item = &WorkspaceConstraint> {
        self.items().iter().map(|r| &r.spec)
    }

    fn items(&self) -> &[Resolved] {
        self.inner.as_deref().map_or(&[], |i| &i.items)
    }

    /// Constraint `i`'s reach per joint `R_j` (m/rad, m/m for a prismatic
    /// joint; len `dof`): the point moves at most `Σ_j R_j·|Δq_j|`.
    /// Panics when `i ≥ len()`, like slice indexing.
    pub fn reach(&self, i: usize) -> &[f64] {
        &self.items()[i].reach
    }

    /// `‖R‖₂` of constraint `i` (m/rad): `‖p(q') − p(q)‖ ≤ ‖R‖₂·‖q' − q‖₂`.
    pub fn sensitivity(&self, i: usize) -> f64 {
        self.items()[i].reach_norm
    }

    /// The position of every constrained point (m, base frame) at joint
    /// positions `q` (len `dof`) into `out` (len `len()`), in the order of
    /// [`Workspace::constraints`]. Allocation-free.
    pub fn points(&self, q: &[f64], out: &mut [[f64; 3]]) -> Result<()> {
        self.check_len("q", q.len(), self.dof())?;
        self.check_len("points", out.len(), self.len())?;
        self.walk(q, |i, p| out[i] = p);
        Ok(())
    }

    /// The clearance (m) of every constraint at `q` (len `dof`) into `out`
    /// (len `len()`), in the order of [`Workspace::constraints`].
    /// Allocation-free.
    pub fn clearances(&self, q: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_len("q", q.len(), self.dof())?;
        self.check_len("clearances", out.len(), self.len())?;
        let items = self.items();
        self.walk(q, |i, p| out[i] = items[i].spec.region.clearance(&p));
        Ok(())
    }

    fn check_len(&self, argument: &'static str, found: usize, expected: usize) -> Result<()> {
        if found == expected {
            Ok(())
        } else {
            Err(Error::DimensionMismatch {
                argument,
                expected,
                found,
            })
        }
    }

    /// Folds the workspace terms of a stop margin into `best` at joint
    /// positions `q` and velocities `v` (both at least `dof` long):
    /// `clearance` for COILC (`a_max = None`) and, for the braking rule,
    /// `clearance − Σ_j R_j·(v_j²/(2 a_max,j) + margin)` — every joint may
    /// travel its braking distance in the worst direction before it halts,
    /// so the point moves at most that far. The reason is
    /// [`StopReason::Workspace`] with the constraint's tag.
    #[inline]
    pub(crate) fn fold_margin(
        &self,
        q: &[f64],
        v: &[f64],
        braking: Option<(&[f64], f64)>,
        best: &mut (f64, StopReason),
    ) {
        let items = self.items();
        if items.is_empty() {
            return;
        }
        self.walk(q, |i, p| {
            let r = &items[i];
            let mut m = r.spec.region.clearance(&p);
            if let Some((a_max, margin)) = braking {
                for ((&rj, &vj), &aj) in r.reach.iter().zip(v).zip(a_max) {
                    m -= rj * (vj * vj / (2.0 * aj) + margin);
                }
            }
            super::stop::take_min(best, m, StopReason::Workspace(r.spec.tag));
        });
    }

    /// Forward kinematics of the constrained points only: walks the chain
    /// to the last link any constraint needs, calling `f(i, p)` with each
    /// constraint's point in the base frame. The same composition as
    /// [`crate::forward_kinematics`] (root rotation, joint placements, the
    /// link frames, the tail to the tool), on the stack.
    #[inline]
    fn walk(&self, q: &[f64], mut f: impl FnMut(usize, [f64; 3])) {
        let Some(inner) = self.inner.as_deref() else {
            return;
        };
        let model = &inner.model;
        let mut next = 0;
        let items = &inner.items;
        while next < items.len() && items[next].link.is_none() {
            f(next, arr(&items[next].local));
            next += 1;
        }
        let dof = model.dof();
        let mut rot: Matrix3<f64> = model.root_rot;
        let mut pos = Vector3::zeros();
        for (l, b) in model
            .bodies
            .iter()
            .enumerate()
            .take(inner.last_link.min(dof - 1) + 1)
        {
            let (r, t) = joint_transform(b, q[l]);
            pos += rot * t;
            rot *= r;
            if next < items.len() && items[next].link == Some(l) {
                let lr = rot * b.to_link_rot;
                let lp = pos + rot * b.to_link_trans;
                while next < items.len() && items[next].link == Some(l) {
                    f(next, arr(&(lp + lr * items[next].local)));
                    next += 1;
                }
            }
        }
        if next < items.len() {
            let tp = pos + rot * model.tail_trans;
            let tr = rot * model.tail_rot;
            while next < items.len() {
                f(next, arr(&(tp + tr * items[next].local)));
                next += 1;
            }
        }
    }
}

#[inline(always)]
fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Where `frame` is on `model`: the link index (`dof` for the tool frame,
/// `None` for the world) and the point in that frame.
fn resolve(model: &Model, spec: WorkspaceConstraint) -> Result<Resolved> {
    let dof = model.dof();
    let frame = spec.frame();
    let p = Vector3::from(spec.point_m);
    let index = |s: &str| s.strip_prefix("link")?.parse::<usize>().ok();
    let (link, local) = if frame == "tip" {
        (Some(dof), p)
    } else if let Some(i) = model.links().iter().position(|s| s.name == frame) {
        (Some(i), p)
    } else if let Some(f) = model.frames().iter().find(|f| f.name() == frame) {
        let t = f.transform();
        let local = t.fixed_view::<3, 3>(0, 0) * p + t.fixed_view::<3, 1>(0, 3);
        (f.parent(), local)
    } else if let Some(n) = index(frame).filter(|n| (1..=dof).contains(n)) {
        (Some(n - 1), p)
    } else {
        let mut names: Vec<&str> = vec!["tip"];
        names.extend(model.links().iter().map(|s| s.name.as_str()));
        names.extend(model.frames().iter().map(|f| f.name()));
        return Err(Error::InvalidParameter {
            name: format!("workspace '{}'.frame", spec.name()),
            reason: format!(
                "model '{}' has no frame '{frame}' (frames: {}; or link1 … link{dof})",
                model.name(),
                names.join(", ")
            ),
        });
    };
    let reach = reach(model, link, &local, spec.name())?;
    let reach_norm = reach.iter().map(|r| r * r).sum::<f64>().sqrt();
    Ok(Resolved {
        spec,
        link,
        local,
        reach,
        reach_norm,
    })
}

/// `R_j` per joint for a point at `local` in link `link`'s frame (see the
/// module docs): the chain length from joint `j`'s origin to the point,
/// with a prismatic joint's travel taken from its position limits.
fn reach(model: &Model, link: Option<usize>, local: &Vector3<f64>, name: &str) -> Result<Vec<f64>> {
    let dof = model.dof();
    let mut out = vec![0.0; dof];
    let Some(link) = link else {
        return Ok(out);
    };
    let bodies = &model.bodies;
    // Length from the last moving frame's origin to the point.
    let tail = if link == dof {
        (model.tail_trans + model.tail_rot * local).norm()
    } else {
        (bodies[link].to_link_trans + bodies[link].to_link_rot * local).norm()
    };
    let last = link.min(dof - 1);
    // Walk back: `acc` = chain length from joint j's origin to the point.
    let mut acc = tail;
    for j in (0..=last).rev() {
        out[j] = match bodies[j].joint {
            JointType::Revolute => acc,
            JointType::Prismatic => 1.0,
        };
        // Joint j's own translation lies upstream of its origin.
        let mut seg = bodies[j].trans.norm();
        if bodies[j].joint == JointType::Prismatic {
            let travel = model.links()[j]
                .limits
                .position
                .map(|(lo, hi)| lo.abs().max(hi.abs()))
                .ok_or_else(|| Error::InvalidParameter {
                    name: format!("workspace '{name}'"),
                    reason: format!(
                        "prismatic joint {} ('{}') lies before the constrained point and has no \
                         position limits; its travel bounds how far the point can move",
                        j + 1,
                        model.links()[j].name
                    ),
                })?;
            seg += travel;
        }
        acc += seg;
    }
    Ok(out)
}
