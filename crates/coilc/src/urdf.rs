//! Serial arms from URDF files.
//!
//! [`load_str`] (and [`load_file`], which reads the file first) turns a URDF
//! description into a [`Model`]:
//!
//! - **The chain.** The tree's root is the one link that is no joint's
//!   child. The arm is the path from the root to a *tip* link: the one named
//!   in [`UrdfOptions::tip`], or, when that is `None`, the child link of the
//!   last movable joint when only one path from the root carries movable
//!   joints (fixed leaves such as `tool0` do not count). Otherwise the
//!   error lists the candidate tips.
//! - **Joints.** `revolute`, `continuous` and `prismatic` joints on the
//!   chain become the model's coordinates, in order from the root, each a
//!   [`JointOrigin`] (`<origin xyz rpy>` composed with the fixed joints
//!   before it, then `<axis>`). Continuous joints have no position limits
//!   even where the file gives `<limit lower upper>`. A `<mimic>` joint on
//!   the chain is refused (coilc has independent coordinates only).
//! - **Rigid merging.** Fixed joints are merged into their parent body, and
//!   every joint *off* the chain (a gripper's fingers, mimic or not) is
//!   locked at 0 and its links merged rigidly into the chain link they hang
//!   from: masses, centres of mass and inertias are combined exactly
//!   (parallel-axis theorem). Merged links stay reachable by name as
//!   [`crate::Frame`]s ([`Model::frame_pose`]); the tip, if it is such a
//!   link, is the model's tool frame.
//! - **Inertia.** `<inertial>` with its `<origin>` (rotated inertia frames
//!   are rotated into the link frame), `<mass>` and `<inertia>`. Links with
//!   zero mass and inertia are accepted. A child link of a movable joint
//!   without `<inertial>` is an error; a fixed-on link without one is a
//!   massless frame. A negative mass or a negative principal moment is an
//!   error; a breach of the triangle inequality is a [`crate::ModelWarning`].
//! - **Limits and friction.** `<limit lower upper velocity effort>` become
//!   position, velocity and torque limits (an `effort` or `velocity` of 0
//!   means none); `<dynamics damping friction>` become viscous and
//!   symmetric Coulomb friction (`τ_f = d·q̇ + f·sign(q̇)`), off with
//!   [`UrdfOptions::rigid`]. URDF has no motor inertia: armature is zero.
//! - **Ignored:** `<visual>`, `<collision>` (and their `package://` mesh
//!   URIs), `<material>`, `<gazebo>`, `<transmission>`, `<calibration>`,
//!   `<safety_controller>`, and attributes coilc does not use. Gravity is
//!   `[0, 0, −9.81]` m/s² in the root link's frame.
//!
//! Every error names the file, the element (and its line) and what was
//! expected ([`Error::Urdf`]).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Matrix4, Vector3};

use crate::error::{Error, Result};
use crate::model::{
    homogeneous, rpy_matrix, split, to_rows, DhConvention, DhRow, JointLimits, JointOrigin,
    JointType, LinkSpec, Model, ModelBuilder, Motor,
};

/// How a URDF file becomes a [`Model`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct UrdfOptions {
    /// The chain's last link; `None`: chosen automatically (see the module
    /// docs), an error listing the candidates when there are several.
    pub tip: Option<String>,
    /// Rigid-body dynamics only: no joint friction from `<dynamics>`.
    pub rigid: bool,
}

/// Largest magnitude accepted for any number in the file: far beyond any
/// arm (kg, m, kg·m², N·m, rad/s), small enough that the mass properties
/// computed from it cannot overflow.
const MAX_ABS: f64 = 1e9;

/// Reads `path` (at most [`crate::persist::MAX_INPUT_BYTES`]) and loads it
/// with [`load_str`]; the file name is used in error messages.
pub fn load_file(path: impl AsRef<Path>, options: &UrdfOptions) -> Result<Model> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let bytes =
        crate::persist::read_capped(path, crate::persist::MAX_INPUT_BYTES).map_err(|e| {
            Error::Urdf {
                file: file.clone(),
                element: "file".into(),
                what: format!("cannot be read: {e}"),
            }
        })?;
    load_bytes(&bytes, &file, options)
}

/// Loads a URDF document from raw bytes (which must be UTF-8), as
/// [`load_str`] does; the entry point of the fuzz target.
pub fn load_bytes(bytes: &[u8], file: &str, options: &UrdfOptions) -> Result<Model> {
    let text = std::str::from_utf8(bytes).map_err(|e| Error::Urdf {
        file: file.to_string(),
        element: "file".into(),
        what: format!("is not UTF-8 text: {e}"),
    })?;
    load_str(text, file, options)
}

/// Loads a URDF document held in `text`; `file` names it in error messages
/// (a path, or a label such as `"<built-in puma560.urdf>"`).
pub fn load_str(text: &str, file: &str, options: &UrdfOptions) -> Result<Model> {
    let err = |element: String, what: String| Error::Urdf {
        file: file.to_string(),
        element,
        what,
    };
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| err("document".into(), format!("is not well-formed XML: {e}")))?;
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(err(
            format!("<{}>", robot.tag_name().name()),
            "expected the root element <robot>".into(),
        ));
    }
    let p = Parser {
        doc: std::marker::PhantomData,
        file,
        lines: LineIndex::new(text),
    };
    let desc = p.robot(robot)?;
    desc.into_model(file, options)
}

// ------------------------------------------------------------- parsing ----

/// One `<link>` as parsed: its inertial parameters in the link frame.
struct UrdfLink {
    name: String,
    line: u32,
    /// `None` when the link has no `<inertial>`.
    inertial: Option<Inertial>,
}

#[derive(Clone, Copy)]
struct Inertial {
    mass: f64,
    /// Centre of mass in the link frame, m.
    com: Vector3<f64>,
    /// Inertia about the centre of mass, link-frame axes, kg·m².
    inertia: Matrix3<f64>,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    /// `floating` or `planar`: more than one coordinate; accepted off the
    /// chain only (locked).
    Multi,
}

struct UrdfJoint {
    name: String,
    line: u32,
    kind: Kind,
    type_name: String,
    parent: usize,
    child: usize,
    origin: Matrix4<f64>,
    axis: Vector3<f64>,
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: Option<f64>,
    effort: Option<f64>,
    damping: f64,
    friction: f64,
    mimic: Option<String>,
}

struct Description {
    name: String,
    links: Vec<UrdfLink>,
    joints: Vec<UrdfJoint>,
}

struct Parser<'a, 'i> {
    /// The nodes parsed borrow the document.
    doc: std::marker::PhantomData<&'a roxmltree::Document<'i>>,
    file: &'a str,
    lines: LineIndex,
}

/// Where each line of a text starts, so that an element's line number is a
/// binary search. (`roxmltree::Document::text_pos_at` counts the lines
/// from the start of the text on every call: the loader asks once per link
/// and joint, which made it quadratic in the file's size — 32,000 links
/// took half a minute.)
struct LineIndex {
    /// Byte offset of the first byte of every line; `starts[0] = 0`.
    starts: Vec<usize>,
}

impl LineIndex {
    fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i + 1),
        );
        Self { starts }
    }

    /// The 1-based line of byte offset `pos` (as `text_pos_at`'s row).
    fn line(&self, pos: usize) -> u32 {
        let row = self.starts.partition_point(|&s| s <= pos);
        u32::try_from(row).unwrap_or(u32::MAX)
    }
}

type Node<'a, 'i> = roxmltree::Node<'a, 'i>;

impl<'a, 'i> Parser<'a, 'i> {
    fn line(&self, n: Node) -> u32 {
        self.lines.line(n.range().start)
    }

    /// `<tag name="…">` at line N, for messages.
    fn label(&self, n: Node) -> String {
        match n.attribute("name") {
            Some(name) => format!(
                "<{} name=\"{name}\"> (line {})",
                n.tag_name().name(),
                self.line(n)
            ),
            None => format!("<{}> (line {})", n.tag_name().name(), self.line(n)),
        }
    }

    fn err(&self, n: Node, what: impl Into<String>) -> Error {
        Error::Urdf {
            file: self.file.to_string(),
            element: self.label(n),
            what: what.into(),
        }
    }

    /// The element inside `owner` the message is about: `<joint name="j">
    /// (line 3) <limit> (line 5)`.
    fn err_in(&self, owner: Node, n: Node, what: impl Into<String>) -> Error {
        Error::Urdf {
            file: self.file.to_string(),
            element: if owner == n {
                self.label(n)
            } else {
                format!("{} {}", self.label(owner), self.label(n))
            },
            what: what.into(),
        }
    }

    fn child<'b>(&self, n: Node<'b, 'i>, tag: &str) -> Option<Node<'b, 'i>> {
        n.children()
            .find(|c| c.is_element() && c.tag_name().name() == tag)
    }

    fn number(&self, owner: Node, n: Node, attr: &str, text: &str) -> Result<f64> {
        let v: f64 = text.trim().parse().map_err(|_| {
            self.err_in(
                owner,
                n,
                format!("attribute `{attr}` = \"{text}\" is not a number"),
            )
        })?;
        if !v.is_finite() || v.abs() > MAX_ABS {
            return Err(self.err_in(
                owner,
                n,
                format!("attribute `{attr}` = \"{text}\" must be finite with magnitude at most {MAX_ABS:e}"),
            ));
        }
        Ok(v)
    }

    fn opt_number(&self, owner: Node, n: Node, attr: &str) -> Result<Option<f64>> {
        n.attribute(attr)
            .map(|t| self.number(owner, n, attr, t))
            .transpose()
    }

    fn req_number(&self, owner: Node, n: Node, attr: &str) -> Result<f64> {
        match n.attribute(attr) {
            Some(t) => self.number(owner, n, attr, t),
            None => Err(self.err_in(owner, n, format!("attribute `{attr}` is missing"))),
        }
    }

    /// A three-number attribute (`xyz`, `rpy`), `default` when absent.
    fn triple(&self, owner: Node, n: Node, attr: &str, default: [f64; 3]) -> Result<Vector3<f64>> {
        let Some(text) = n.attribute(attr) else {
            return Ok(Vector3::from(default));
        };
        let parts: Vec<&str> = text.split_whitespace().collect();
        if parts.len() != 3 {
            return Err(self.err_in(
                owner,
                n,
                format!(
                    "attribute `{attr}` = \"{text}\" needs three numbers, has {}",
                    parts.len()
                ),
            ));
        }
        let mut v = [0.0; 3];
        for (x, t) in v.iter_mut().zip(&parts) {
            *x = self.number(owner, n, attr, t)?;
        }
        Ok(Vector3::from(v))
    }

    /// `<origin xyz rpy>` inside `n`, as parent ← child (identity when
    /// absent).
    fn origin(&self, owner: Node, n: Node) -> Result<Matrix4<f64>> {
        let Some(o) = self.child(n, "origin") else {
            return Ok(Matrix4::identity());
        };
        let xyz = self.triple(owner, o, "xyz", [0.0; 3])?;
        let rpy = self.triple(owner, o, "rpy", [0.0; 3])?;
        Ok(homogeneous(&rpy_matrix([rpy.x, rpy.y, rpy.z]), &xyz))
    }

    fn robot(&self, robot: Node) -> Result<Description> {
        let mut links: Vec<UrdfLink> = Vec::new();
        let mut by_name: HashMap<String, usize> = HashMap::new();
        for n in robot
            .children()
            .filter(|c| c.is_element() && c.tag_name().name() == "link")
        {
            let name = n
                .attribute("name")
                .ok_or_else(|| self.err(n, "attribute `name` is missing"))?;
            if by_name.insert(name.to_string(), links.len()).is_some() {
                return Err(self.err(n, format!("a second link is called `{name}`")));
            }
            let inertial = match self.child(n, "inertial") {
                Some(i) => Some(self.inertial(n, i)?),
                None => None,
            };
            links.push(UrdfLink {
                name: name.to_string(),
                line: self.line(n),
                inertial,
            });
        }
        if links.is_empty() {
            return Err(self.err(robot, "has no <link> elements"));
        }
        let mut joints = Vec::new();
        let mut joint_names: HashMap<String, ()> = HashMap::new();
        for n in robot
            .children()
            .filter(|c| c.is_element() && c.tag_name().name() == "joint")
        {
            let j = self.joint(n, &by_name)?;
            if joint_names.insert(j.name.clone(), ()).is_some() {
                return Err(self.err(n, format!("a second joint is called `{}`", j.name)));
            }
            joints.push(j);
        }
        Ok(Description {
            name: robot.attribute("name").unwrap_or("robot").to_string(),
            links,
            joints,
        })
    }

    fn inertial(&self, link: Node, n: Node) -> Result<Inertial> {
        let frame = self.origin(link, n)?;
        let (r, com) = split(&frame);
        let m = self
            .child(n, "mass")
            .ok_or_else(|| self.err_in(link, n, "needs a <mass value=\"…\"> element"))?;
        let mass = self.req_number(link, m, "value")?;
        if mass < 0.0 {
            return Err(self.err_in(
                link,
                m,
                format!("mass {mass} kg is negative (expected ≥ 0)"),
            ));
        }
        let i = self
            .child(n, "inertia")
            .ok_or_else(|| self.err_in(link, n, "needs an <inertia ixx … izz> element"))?;
        let mut v = [0.0; 6];
        for (x, a) in v.iter_mut().zip(["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]) {
            *x = self.req_number(link, i, a)?;
        }
        let [xx, xy, xz, yy, yz, zz] = v;
        let local = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        // Eigenvalues of the scaled matrix: exact sign information without
        // any risk of overflow inside the iteration.
        let scale = local.abs().max();
        if scale > 0.0 {
            let eig = (local / scale).symmetric_eigenvalues() * scale;
            let min = eig.min();
            if min < -1e-12 * scale {
                return Err(self.err_in(
                    link,
                    i,
                    format!(
                        "inertia has a negative principal moment ({:.4e}, {:.4e}, {:.4e} kg·m²): expected a positive semi-definite tensor",
                        eig[0], eig[1], eig[2]
                    ),
                ));
            }
        }
        Ok(Inertial {
            mass,
            com,
            inertia: r * local * r.transpose(),
        })
    }

    fn joint(&self, n: Node, links: &HashMap<String, usize>) -> Result<UrdfJoint> {
        let name = n
            .attribute("name")
            .ok_or_else(|| self.err(n, "attribute `name` is missing"))?
            .to_string();
        let type_name = n
            .attribute("type")
            .ok_or_else(|| self.err(n, "attribute `type` is missing"))?;
        let kind = match type_name {
            "revolute" => Kind::Revolute,
            "continuous" => Kind::Continuous,
            "prismatic" => Kind::Prismatic,
            "fixed" => Kind::Fixed,
            "floating" | "planar" => Kind::Multi,
            other => {
                return Err(self.err(
                    n,
                    format!(
                        "unknown joint type `{other}` (expected revolute, continuous, prismatic, fixed, floating or planar)"
                    ),
                ))
            }
        };
        let end = |tag: &str| -> Result<usize> {
            let e = self
                .child(n, tag)
                .ok_or_else(|| self.err(n, format!("needs a <{tag} link=\"…\"> element")))?;
            let l = e
                .attribute("link")
                .ok_or_else(|| self.err_in(n, e, "attribute `link` is missing"))?;
            links.get(l).copied().ok_or_else(|| {
                self.err_in(
                    n,
                    e,
                    format!("names link `{l}`, which the file does not define"),
                )
            })
        };
        let parent = end("parent")?;
        let child = end("child")?;
        if parent == child {
            return Err(self.err(n, "its parent and child are the same link (a loop)"));
        }
        let origin = self.origin(n, n)?;
        let moving = matches!(kind, Kind::Revolute | Kind::Continuous | Kind::Prismatic);
        let mut axis = Vector3::x();
        if moving {
            if let Some(a) = self.child(n, "axis") {
                axis = self.triple(n, a, "xyz", [1.0, 0.0, 0.0])?;
                if axis.norm() < 1e-12 {
                    return Err(self.err_in(
                        n,
                        a,
                        format!(
                            "the axis of a {type_name} joint must be non-zero, got \"{}\"",
                            a.attribute("xyz").unwrap_or("")
                        ),
                    ));
                }
            }
        }
        let (mut lower, mut upper, mut velocity, mut effort) = (None, None, None, None);
        if moving {
            if let Some(l) = self.child(n, "limit") {
                lower = self.opt_number(n, l, "lower")?;
                upper = self.opt_number(n, l, "upper")?;
                velocity = self.opt_number(n, l, "velocity")?;
                effort = self.opt_number(n, l, "effort")?;
                for (what, v) in [("velocity", velocity), ("effort", effort)] {
                    if v.is_some_and(|v| v < 0.0) {
                        return Err(self.err_in(
                            n,
                            l,
                            format!("`{what}` must not be negative, got {}", v.unwrap_or(0.0)),
                        ));
                    }
                }
                if kind != Kind::Continuous {
                    if let (Some(lo), Some(hi)) = (lower, upper) {
                        if lo > hi {
                            return Err(self.err_in(
                                n,
                                l,
                                format!("lower = {lo} is above upper = {hi}"),
                            ));
                        }
                    }
                }
            }
        }
        let (mut damping, mut friction) = (0.0, 0.0);
        if moving {
            if let Some(d) = self.child(n, "dynamics") {
                damping = self.opt_number(n, d, "damping")?.unwrap_or(0.0);
                friction = self.opt_number(n, d, "friction")?.unwrap_or(0.0);
                if damping < 0.0 || friction < 0.0 {
                    return Err(self.err_in(
                        n,
                        d,
                        format!("damping {damping} and friction {friction} must not be negative"),
                    ));
                }
            }
        }
        let mimic = match self.child(n, "mimic") {
            Some(m) => Some(
                m.attribute("joint")
                    .ok_or_else(|| self.err_in(n, m, "attribute `joint` is missing"))?
                    .to_string(),
            ),
            None => None,
        };
        Ok(UrdfJoint {
            name,
            line: self.line(n),
            kind,
            type_name: type_name.to_string(),
            parent,
            child,
            origin,
            axis,
            lower,
            upper,
            velocity,
            effort,
            damping,
            friction,
            mimic,
        })
    }
}

// ------------------------------------------------------------ assembly ----

/// The link tree of a description: each link's parent joint, each link's
/// child joints, and a root-first order.
struct Tree {
    parent_joint: Vec<Option<usize>>,
    children: Vec<Vec<usize>>,
    order: Vec<usize>,
}

/// The chain to the tip and where every link sits on it.
struct Chain {
    /// The chain's joints, root to tip.
    joints: Vec<usize>,
    /// Per joint, its coordinate (1-based) if it moves and is on the chain.
    coord_of_joint: Vec<Option<usize>>,
    /// Body of every link (0: the fixed root, k: after the k-th coordinate).
    body: Vec<usize>,
    /// Every link's pose in its body's frame (joints off the chain at 0).
    pose: Vec<Matrix4<f64>>,
    dof: usize,
}

/// Mass properties per body, in the body's frame.
struct Masses {
    mass: Vec<f64>,
    com: Vec<Vector3<f64>>,
    inertia: Vec<Matrix3<f64>>,
}

fn urdf_err(file: &str, element: String, what: String) -> Error {
    Error::Urdf {
        file: file.to_string(),
        element,
        what,
    }
}

fn joint_label(j: &UrdfJoint) -> String {
    format!("<joint name=\"{}\"> (line {})", j.name, j.line)
}

impl Description {
    fn link_label(&self, i: usize) -> String {
        format!(
            "<link name=\"{}\"> (line {})",
            self.links[i].name, self.links[i].line
        )
    }

    fn moves(&self, k: usize) -> bool {
        matches!(
            self.joints[k].kind,
            Kind::Revolute | Kind::Continuous | Kind::Prismatic | Kind::Multi
        )
    }

    fn into_model(self, file: &str, options: &UrdfOptions) -> Result<Model> {
        let tree = self.tree(file)?;
        let tip = self.tip(file, options, &tree)?;
        let chain = self.chain(file, &tree, tip)?;
        let masses = self.masses(&chain);
        // The model: one link per chain coordinate.
        let mut builder = ModelBuilder::new(self.name.clone(), DhConvention::Standard)
            .gravity([0.0, 0.0, -9.81])
            .friction(!options.rigid)
            .armature(false);
        for &k in &chain.joints {
            let Some(b) = chain.coord_of_joint[k] else {
                continue;
            };
            let (spec, origin) = self.link_spec(file, &chain, &masses, k, b)?;
            builder = builder.joint_link(spec, origin);
        }
        // The tip as tool frame; every other merged link as a named frame.
        builder = builder.tool(chain.pose[tip]);
        if chain.body[tip] == 0 {
            return Err(urdf_err(
                file,
                self.link_label(tip),
                "no movable joint lies between the root and this tip: expected a tip beyond at least one revolute, continuous or prismatic joint".into(),
            ));
        }
        for (i, link) in self.links.iter().enumerate() {
            let is_body_link =
                tree.parent_joint[i].is_some_and(|k| chain.coord_of_joint[k].is_some());
            if !is_body_link {
                let parent = chain.body[i].checked_sub(1);
                builder = builder.frame(link.name.clone(), parent, chain.pose[i]);
            }
        }
        builder
            .build()
            .map_err(|e| self.builder_error(file, &chain, e))
    }

    /// A builder error about model link `i` named by its URDF joint.
    fn builder_error(&self, file: &str, chain: &Chain, e: Error) -> Error {
        match e {
            Error::InvalidModel {
                link: Some(i),
                what,
            } => {
                let k = chain
                    .joints
                    .iter()
                    .copied()
                    .filter(|&k| chain.coord_of_joint[k].is_some())
                    .nth(i);
                match k {
                    Some(k) => urdf_err(
                        file,
                        format!(
                            "{} and the links fixed to {}",
                            joint_label(&self.joints[k]),
                            self.links[self.joints[k].child].name
                        ),
                        what,
                    ),
                    None => urdf_err(file, "<robot>".into(), what),
                }
            }
            Error::InvalidModel { link: None, what } => urdf_err(file, "<robot>".into(), what),
            other => other,
        }
    }

    /// Parent joints (a second one is an error), the one root, children
    /// lists and a root-first order (iterative: no recursion on deep files).
    fn tree(&self, file: &str) -> Result<Tree> {
        let err = |element: String, what: String| urdf_err(file, element, what);
        let n = self.links.len();
        let mut parent_joint: Vec<Option<usize>> = vec![None; n];
        for (k, j) in self.joints.iter().enumerate() {
            if let Some(other) = parent_joint[j.child] {
                return Err(err(
                    joint_label(j),
                    format!(
                        "link `{}` already has parent joint `{}`: a link has at most one parent (a tree, not a graph)",
                        self.links[j.child].name, self.joints[other].name
                    ),
                ));
            }
            parent_joint[j.child] = Some(k);
        }
        let roots: Vec<usize> = (0..n).filter(|&i| parent_joint[i].is_none()).collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => return Err(err(
                "<robot>".into(),
                "every link is some joint's child: the joints form a loop (expected one root link)"
                    .into(),
            )),
            many => {
                let names: Vec<&str> = many.iter().map(|&i| self.links[i].name.as_str()).collect();
                return Err(err(
                    "<robot>".into(),
                    format!(
                        "the links form {} separate trees, with roots {}: expected one root link",
                        many.len(),
                        names.join(", ")
                    ),
                ));
            }
        };
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (k, j) in self.joints.iter().enumerate() {
            children[j.parent].push(k);
        }
        let mut order = Vec::with_capacity(n);
        order.push(root);
        let mut head = 0;
        while head < order.len() {
            let l = order[head];
            head += 1;
            for &k in &children[l] {
                order.push(self.joints[k].child);
            }
        }
        if order.len() < n {
            let mut seen = vec![false; n];
            for &l in &order {
                seen[l] = true;
            }
            let cut: Vec<&str> = (0..n)
                .filter(|&i| !seen[i])
                .map(|i| self.links[i].name.as_str())
                .collect();
            return Err(err(
                "<robot>".into(),
                format!(
                    "links {} are not reachable from the root `{}`: their joints form a loop",
                    cut.join(", "),
                    self.links[root].name
                ),
            ));
        }
        Ok(Tree {
            parent_joint,
            children,
            order,
        })
    }

    /// The tip: given, or the one leaf of the movable tree.
    fn tip(&self, file: &str, options: &UrdfOptions, tree: &Tree) -> Result<usize> {
        let err = |element: String, what: String| urdf_err(file, element, what);
        if let Some(t) = &options.tip {
            return self.links.iter().position(|l| &l.name == t).ok_or_else(|| {
                err(
                    format!("tip `{t}`"),
                    format!(
                        "is not a link of the file (links: {})",
                        self.links
                            .iter()
                            .map(|l| l.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            });
        }
        // Whether a link's subtree holds a movable joint, leaves first.
        let mut below = vec![false; self.links.len()];
        for &l in tree.order.iter().rev() {
            below[l] = tree.children[l]
                .iter()
                .any(|&k| self.moves(k) || below[self.joints[k].child]);
        }
        let tips: Vec<usize> = self
            .joints
            .iter()
            .enumerate()
            .filter(|&(k, j)| self.moves(k) && !below[j.child])
            .map(|(_, j)| j.child)
            .collect();
        match tips.as_slice() {
            [t] => Ok(*t),
            [] => Err(err(
                "<robot>".into(),
                "has no revolute, continuous or prismatic joint: an arm needs at least one".into(),
            )),
            many => {
                let names: Vec<&str> = many.iter().map(|&i| self.links[i].name.as_str()).collect();
                Err(err(
                    "<robot>".into(),
                    format!(
                        "the tree branches into {} chains of movable joints: choose the tip link (--tip, or `tip` in the experiment file) among {}",
                        many.len(),
                        names.join(", ")
                    ),
                ))
            }
        }
    }

    /// The chain's joints root to tip (no multi-DOF or mimic joint on it),
    /// each link's body and pose, and the moving links' inertials present.
    fn chain(&self, file: &str, tree: &Tree, tip: usize) -> Result<Chain> {
        let err = |element: String, what: String| urdf_err(file, element, what);
        let mut chain = Vec::new();
        let mut l = tip;
        while let Some(k) = tree.parent_joint[l] {
            chain.push(k);
            l = self.joints[k].parent;
        }
        chain.reverse();
        for &k in &chain {
            let j = &self.joints[k];
            if j.kind == Kind::Multi {
                return Err(err(
                    joint_label(j),
                    format!(
                        "a {} joint on the chain to `{}`: only revolute, continuous, prismatic and fixed joints are supported there",
                        j.type_name, self.links[tip].name
                    ),
                ));
            }
            if self.moves(k) {
                if let Some(m) = &j.mimic {
                    return Err(err(
                        joint_label(j),
                        format!(
                            "mimics joint `{m}`, and is on the chain to `{}`: coilc's coordinates are independent, so a mimic joint can only be off the chain (where it is locked at 0)",
                            self.links[tip].name
                        ),
                    ));
                }
            }
        }
        let n = self.links.len();
        let mut body = vec![0usize; n];
        let mut pose = vec![Matrix4::identity(); n];
        let mut coord_of_joint = vec![None; self.joints.len()];
        let mut dof = 0;
        for &k in &chain {
            if self.moves(k) {
                dof += 1;
                coord_of_joint[k] = Some(dof);
            }
        }
        for &l in &tree.order {
            if let Some(k) = tree.parent_joint[l] {
                let j = &self.joints[k];
                match coord_of_joint[k] {
                    Some(b) => {
                        body[l] = b;
                        pose[l] = Matrix4::identity();
                    }
                    None => {
                        body[l] = body[j.parent];
                        pose[l] = pose[j.parent] * j.origin;
                    }
                }
            }
        }
        // A moving link needs its inertial parameters stated.
        for &k in &chain {
            if coord_of_joint[k].is_some() {
                let c = self.joints[k].child;
                if self.links[c].inertial.is_none() {
                    return Err(err(
                        self.link_label(c),
                        format!(
                            "has no <inertial> element, but joint `{}` moves it: expected its mass, centre of mass and inertia (zero values are accepted)",
                            self.joints[k].name
                        ),
                    ));
                }
            }
        }
        Ok(Chain {
            joints: chain,
            coord_of_joint,
            body,
            pose,
            dof,
        })
    }

    /// Mass, centre of mass and inertia about it per body, every merged
    /// link's inertial moved into its body's frame.
    fn masses(&self, chain: &Chain) -> Masses {
        let dof = chain.dof;
        let mut mass = vec![0.0; dof + 1];
        let mut first = vec![Vector3::zeros(); dof + 1];
        for (i, link) in self.links.iter().enumerate() {
            if let Some(x) = &link.inertial {
                let (r, t) = split(&chain.pose[i]);
                mass[chain.body[i]] += x.mass;
                first[chain.body[i]] += (r * x.com + t) * x.mass;
            }
        }
        let com: Vec<Vector3<f64>> = (0..=dof)
            .map(|b| {
                if mass[b] > 0.0 {
                    first[b] / mass[b]
                } else {
                    Vector3::zeros()
                }
            })
            .collect();
        let mut inertia = vec![Matrix3::zeros(); dof + 1];
        for (i, link) in self.links.iter().enumerate() {
            if let Some(x) = &link.inertial {
                let (r, t) = split(&chain.pose[i]);
                let d = r * x.com + t - com[chain.body[i]];
                inertia[chain.body[i]] += r * x.inertia * r.transpose()
                    + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * x.mass;
            }
        }
        Masses { mass, com, inertia }
    }

    /// The model link of chain joint `k` (coordinate `b`) and its general
    /// joint origin.
    fn link_spec(
        &self,
        file: &str,
        chain: &Chain,
        masses: &Masses,
        k: usize,
        b: usize,
    ) -> Result<(LinkSpec, JointOrigin)> {
        let j = &self.joints[k];
        let placement = chain.pose[j.parent] * j.origin;
        let (r, t) = split(&placement);
        let joint = match j.kind {
            Kind::Prismatic => JointType::Prismatic,
            _ => JointType::Revolute,
        };
        let position = match (j.kind, j.lower, j.upper) {
            (Kind::Continuous, _, _) => None,
            (_, Some(lo), Some(hi)) if lo < hi => Some((lo, hi)),
            (_, Some(lo), Some(hi)) => {
                // lo == hi (lo > hi was refused while parsing).
                return Err(urdf_err(
                    file,
                    joint_label(j),
                    format!(
                        "<limit lower=\"{lo}\" upper=\"{hi}\"> leaves no range of motion: make the joint fixed, or give lower < upper"
                    ),
                ));
            }
            _ => None,
        };
        let ic = masses.inertia[b];
        let ic = (ic + ic.transpose()) * 0.5;
        let com = masses.com[b];
        let spec = LinkSpec {
            name: self.links[j.child].name.clone(),
            joint,
            dh: DhRow::default(),
            mass: masses.mass[b],
            com: [com.x, com.y, com.z],
            inertia: to_rows(&ic),
            motor: Motor {
                gear_ratio: 1.0,
                inertia: 0.0,
                viscous: j.damping,
                coulomb: [j.friction, -j.friction],
            },
            limits: JointLimits {
                position,
                velocity: j.velocity.filter(|&v| v > 0.0),
                torque: j.effort.filter(|&v| v > 0.0),
            },
        };
        let origin = JointOrigin {
            rotation: to_rows(&r),
            translation: [t.x, t.y, t.z],
            axis: [j.axis.x, j.axis.y, j.axis.z],
        };
        Ok((spec, origin))
    }
}

#[cfg(test)]
mod line_tests {
    use super::LineIndex;

    #[test]
    fn line_numbers_agree_with_roxmltree() {
        // A second algorithm: roxmltree's own (linear per call) count.
        let text = "<robot name=\"r\">\n\n  <link name=\"a\"/>\r\n<link\nname=\"b\"/>\n</robot>";
        let doc = roxmltree::Document::parse(text).unwrap();
        let idx = LineIndex::new(text);
        for pos in 0..text.len() {
            if text.is_char_boundary(pos) {
                assert_eq!(idx.line(pos), doc.text_pos_at(pos).row, "byte {pos}");
            }
        }
        for n in doc.descendants() {
            assert_eq!(
                idx.line(n.range().start),
                doc.text_pos_at(n.range().start).row
            );
        }
    }
}
