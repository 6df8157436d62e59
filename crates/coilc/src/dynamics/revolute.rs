//! Fast path for chains whose every joint is revolute with a placement
//! `E(q) = Rx(α)·Rz(q + φ)` (every DH arm; see [`RxForm`]).
//!
//! Same algorithms and conventions as the general path (`rnea.rs`,
//! `crba.rs`, `aba.rs`), rewritten around the structure of `E`:
//!
//! - `Eᵀx` and `E x` are two planar rotations (8 multiplications) instead
//!   of a 3×3 product, and `E` itself is never formed; only `cos θ`,
//!   `sin θ` are stored per link.
//! - Symmetric 3×3 blocks are kept as 6 numbers ([`Sym3`]) and the
//!   sandwich `E·S·Eᵀ` is two planar sandwiches (half-angle form, with
//!   `cos 2α`, `sin 2α` precomputed at build time).
//! - Joint axes are `e_z`, so `S`, `Sᵀ`, `U = Iᴬ S` and `v × S q̇` are
//!   component picks, and skew products are written out.
//!
//! Dispatch: each algorithm's `*_core` checks [`all_rx`] once per call (a
//! few loads) and runs this path, else the general one.

use nalgebra::Vector3;

use super::friction;
use crate::data::{Data, LinkWork};
use crate::model::{homogeneous, Body, Model, RxForm};

type V3 = Vector3<f64>;
/// Row-major general 3×3 (the ABA coupling block `B`).
pub(crate) type M3 = [[f64; 3]; 3];

/// Whether every body has the fast form, so the functions of this module
/// apply.
#[inline(always)]
pub(crate) fn all_rx(model: &Model) -> bool {
    model.bodies.iter().all(|b| b.rx_ok)
}

/// A symmetric 3×3 matrix by its six distinct entries.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Sym3 {
    pub xx: f64,
    pub yy: f64,
    pub zz: f64,
    pub xy: f64,
    pub xz: f64,
    pub yz: f64,
}

impl Sym3 {
    #[inline(always)]
    pub(crate) fn from_matrix(m: &nalgebra::Matrix3<f64>) -> Self {
        Self {
            xx: m[(0, 0)],
            yy: m[(1, 1)],
            zz: m[(2, 2)],
            xy: m[(0, 1)],
            xz: m[(0, 2)],
            yz: m[(1, 2)],
        }
    }

    #[inline(always)]
    fn diag(d: f64) -> Self {
        Self {
            xx: d,
            yy: d,
            zz: d,
            ..Self::default()
        }
    }

    /// `S·(x, y, 0)`: the velocity-product terms have no z component.
    #[inline(always)]
    fn mul_xy(&self, x: f64, y: f64) -> V3 {
        V3::new(
            self.xx * x + self.xy * y,
            self.xy * x + self.yy * y,
            self.xz * x + self.yz * y,
        )
    }

    #[inline(always)]
    fn add(&mut self, o: &Self) {
        self.xx += o.xx;
        self.yy += o.yy;
        self.zz += o.zz;
        self.xy += o.xy;
        self.xz += o.xz;
        self.yz += o.yz;
    }

    /// `S − u·wᵀ` where `u·wᵀ` is known to be symmetric (`w ∥ u`).
    #[inline(always)]
    fn sub_outer(&self, u: &V3, w: &V3) -> Self {
        Self {
            xx: self.xx - u.x * w.x,
            yy: self.yy - u.y * w.y,
            zz: self.zz - u.z * w.z,
            xy: self.xy - u.x * w.y,
            xz: self.xz - u.x * w.z,
            yz: self.yz - u.y * w.z,
        }
    }

    /// `Rz(θ)·S·Rz(θ)ᵀ` with `c = cos θ`, `s = sin θ`, `c2 = cos 2θ`,
    /// `s2 = sin 2θ`: the xy block rotates by 2θ about its mean (the
    /// half-angle form needs 6 multiplications, the direct one 12), the
    /// (xz, yz) column by θ.
    #[inline(always)]
    fn rot_z(&self, c: f64, s: f64, c2: f64, s2: f64) -> Self {
        let hd = 0.5 * (self.xx - self.yy);
        let mean = 0.5 * (self.xx + self.yy);
        let t = c2 * hd - s2 * self.xy;
        Self {
            xx: mean + t,
            yy: mean - t,
            zz: self.zz,
            xy: s2 * hd + c2 * self.xy,
            xz: c * self.xz - s * self.yz,
            yz: s * self.xz + c * self.yz,
        }
    }

    /// `Rx(α)·S·Rx(α)ᵀ`, the same in the yz plane.
    #[inline(always)]
    fn rot_x(&self, r: &RxForm) -> Self {
        let hd = 0.5 * (self.yy - self.zz);
        let mean = 0.5 * (self.yy + self.zz);
        let t = r.c2a * hd - r.s2a * self.yz;
        Self {
            xx: self.xx,
            yy: mean + t,
            zz: mean - t,
            yz: r.s2a * hd + r.c2a * self.yz,
            xy: r.ca * self.xy - r.sa * self.xz,
            xz: r.sa * self.xy + r.ca * self.xz,
        }
    }

    /// `E·S·Eᵀ` for `E = Rx(α)·Rz(θ)`.
    #[inline(always)]
    fn rotated(&self, x: &Xf) -> Self {
        let (c, s) = (x.c, x.s);
        self.rot_z(c, s, c * c - s * s, 2.0 * c * s).rot_x(x.r)
    }
}

/// The joint placement `E = Rx(α)·Rz(θ)` of one link at the current `q`.
#[derive(Clone, Copy)]
struct Xf<'a> {
    r: &'a RxForm,
    c: f64,
    s: f64,
}

impl Xf<'_> {
    /// `Eᵀx = Rz(θ)ᵀ·(Rx(α)ᵀ·x)`: parent-frame coordinates to this frame.
    #[inline(always)]
    fn down(&self, x: &V3) -> V3 {
        let (ca, sa) = (self.r.ca, self.r.sa);
        let y1 = ca * x.y + sa * x.z;
        let y2 = ca * x.z - sa * x.y;
        V3::new(self.c * x.x + self.s * y1, self.c * y1 - self.s * x.x, y2)
    }

    /// `E x = Rx(α)·(Rz(θ)·x)`: this frame's coordinates to the parent's.
    #[inline(always)]
    fn up(&self, x: &V3) -> V3 {
        let (ca, sa) = (self.r.ca, self.r.sa);
        let y0 = self.c * x.x - self.s * x.y;
        let y1 = self.s * x.x + self.c * x.y;
        V3::new(y0, ca * y1 - sa * x.z, sa * y1 + ca * x.z)
    }

    /// `E·B·Eᵀ` of a general 3×3: planar rotations of rows and columns
    /// (xy by θ, then yz by α).
    #[inline(always)]
    fn sandwich(&self, b: &mut M3) {
        let (c, s) = (self.c, self.s);
        for j in 0..3 {
            let (x, y) = (b[0][j], b[1][j]);
            b[0][j] = c * x - s * y;
            b[1][j] = s * x + c * y;
        }
        for row in b.iter_mut() {
            let (x, y) = (row[0], row[1]);
            row[0] = c * x - s * y;
            row[1] = s * x + c * y;
        }
        let (c, s) = (self.r.ca, self.r.sa);
        for j in 0..3 {
            let (x, y) = (b[1][j], b[2][j]);
            b[1][j] = c * x - s * y;
            b[2][j] = s * x + c * y;
        }
        for row in b.iter_mut() {
            let (x, y) = (row[1], row[2]);
            row[1] = c * x - s * y;
            row[2] = s * x + c * y;
        }
    }
}

/// Computes and stores `cos θ`, `sin θ` of every joint, `θ = q + φ`: the
/// only transcendental work, one `sin_cos` per joint.
#[inline(always)]
fn angles(bodies: &[Body], links: &mut [LinkWork], q: &[f64]) {
    use super::trig;
    // One range check for all joints, then a branch-free loop.
    if bodies
        .iter()
        .zip(q)
        .all(|(b, &qi)| trig::in_range(qi + b.rx.offset))
    {
        for ((b, l), &qi) in bodies.iter().zip(links.iter_mut()).zip(q) {
            let (s, c) = trig::sin_cos_reduced(qi + b.rx.offset);
            l.c = c;
            l.s = s;
        }
    } else {
        for ((b, l), &qi) in bodies.iter().zip(links.iter_mut()).zip(q) {
            let (s, c) = trig::sin_cos(qi + b.rx.offset);
            l.c = c;
            l.s = s;
        }
    }
}

/// The placement of a link from its body and the stored angle.
#[inline(always)]
fn xf<'a>(b: &'a Body, l: &LinkWork) -> Xf<'a> {
    Xf {
        r: &b.rx,
        c: l.c,
        s: l.s,
    }
}

/// Tip-to-base force pass shared by the RNEA variants: `τᵢ = nᵢ·e_z`, and
/// each link's force moved into its parent (`f' = E f`, `n' = E n + r × f'`).
#[inline(always)]
fn backward_forces(bodies: &[Body], links: &mut [LinkWork], tau: &mut [f64]) {
    let n = bodies.len();
    let (links, tau) = (&mut links[..n], &mut tau[..n]);
    for i in (1..n).rev() {
        let b = &bodies[i];
        let l = &links[i];
        let x = xf(b, l);
        let (nn, ff) = (l.n, l.f);
        tau[i] = nn.z;
        let fp = x.up(&ff);
        let np = x.up(&nn) + b.trans.cross(&fp);
        let p = &mut links[i - 1];
        p.n += np;
        p.f += fp;
    }
    if n > 0 {
        tau[0] = links[0].n.z;
    }
}

/// The RNEA recursion into `data.tau` (see `rnea::rnea_core`).
#[inline(always)]
pub(crate) fn rnea_core(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    with_gravity: bool,
) {
    if qd.is_none() && qdd.is_none() {
        // Gravity only: no velocities, so only the base's −g propagates
        // (a pure rotation per link) and the force is (h × a, m a).
        let g = if with_gravity {
            -model.gravity
        } else {
            V3::zeros()
        };
        gravity_core(model, data, q, g);
        return;
    }
    let bodies = &model.bodies[..];
    let n = bodies.len();
    let links = &mut data.links[..n];
    let (q, qd, qdd) = (&q[..n], qd.map(|x| &x[..n]), qdd.map(|x| &x[..n]));
    angles(bodies, links, q);
    let mut pw = V3::zeros();
    let mut pv = V3::zeros();
    let mut pwd = V3::zeros();
    let mut pa = if with_gravity {
        -model.gravity
    } else {
        V3::zeros()
    };
    for i in 0..n {
        let b = &bodies[i];
        let x = xf(b, &links[i]);
        let r = b.trans;
        let mut w = x.down(&pw);
        let v = x.down(&(pv + pw.cross(&r)));
        let mut wd = x.down(&pwd);
        let mut a = x.down(&(pa + pwd.cross(&r)));
        if let Some(qd) = qd {
            // v × (q̇ e_z) with x × e_z = (x_y, −x_x, 0).
            let qdi = qd[i];
            wd.x += w.y * qdi;
            wd.y -= w.x * qdi;
            a.x += v.y * qdi;
            a.y -= v.x * qdi;
            w.z += qdi;
        }
        if let Some(qdd) = qdd {
            wd.z += qdd[i];
        }
        // f = I a + v ×* (I v).
        let mut nn = b.ibar * wd + b.h.cross(&a);
        let mut ff = a * b.mass - b.h.cross(&wd);
        if qd.is_some() {
            let n0 = b.ibar * w + b.h.cross(&v);
            let f0 = v * b.mass - b.h.cross(&w);
            nn += w.cross(&n0) + v.cross(&f0);
            ff += w.cross(&f0);
        }
        let l = &mut links[i];
        l.n = nn;
        l.f = ff;
        pw = w;
        pv = v;
        pwd = wd;
        pa = a;
    }
    backward_forces(bodies, links, &mut data.tau);
}

/// Gravity torque with base acceleration `g0` (= −gravity).
#[inline(always)]
fn gravity_core(model: &Model, data: &mut Data, q: &[f64], g0: V3) {
    let bodies = &model.bodies[..];
    let n = bodies.len();
    let links = &mut data.links[..n];
    angles(bodies, links, q);
    let mut pa = g0;
    for (b, l) in bodies.iter().zip(links.iter_mut()) {
        let a = xf(b, l).down(&pa);
        l.n = b.h.cross(&a);
        l.f = a * b.mass;
        pa = a;
    }
    backward_forces(bodies, links, &mut data.tau);
}

/// The CRBA into `data.mass` (see `crba::crba_core`): composite inertias
/// tip to base in local frames, `F = I_c e_z` walked down to the base.
#[inline(always)]
pub(crate) fn crba_core(model: &Model, data: &mut Data, q: &[f64]) {
    let bodies = &model.bodies[..];
    let n = bodies.len();
    let links = &mut data.links[..n];
    let m = &mut data.mass.as_mut_slice()[..n * n];
    angles(bodies, links, q);
    for (l, b) in links.iter_mut().zip(bodies) {
        l.cm = b.mass;
        l.ch = b.h;
        l.sa = Sym3::from_matrix(&b.ibar);
    }
    // Tip to base. At step i the composite inertia of subtree i is complete;
    // F_i = I_c e_z joins the forces F_k (k > i) already walked down to
    // frame i, and all of them move to frame i − 1 together. Walking level by
    // level (rather than each F_k to the base in turn) keeps the same flops
    // but makes the transforms of one level independent of each other, so
    // they overlap in the pipeline instead of forming one serial chain.
    for i in (0..n).rev() {
        let (cm, ch, ci) = (links[i].cm, links[i].ch, links[i].sa);
        // F = I_c e_z = (Ī e_z, −h × e_z), kept in `n`, `f`.
        links[i].n = V3::new(ci.xz, ci.yz, ci.zz);
        links[i].f = V3::new(-ch.y, ch.x, 0.0);
        m[i * n + i] = ci.zz + bodies[i].armature;
        if i == 0 {
            break;
        }
        let b = &bodies[i];
        let x = xf(b, &links[i]);
        let r = b.trans;
        let j = i - 1;
        if j == 0 {
            // Last level: only M_k0 = n_z in frame 0 is needed.
            for k in i..n {
                let l = &links[k];
                let ff = x.up(&l.f);
                let nz = x.up(&l.n).z + r.x * ff.y - r.y * ff.x;
                m[k * n] = nz;
                m[k] = nz;
            }
        } else {
            for k in i..n {
                let l = &mut links[k];
                let ff = x.up(&l.f);
                let nn = x.up(&l.n) + r.cross(&ff);
                l.f = ff;
                l.n = nn;
                m[k * n + j] = nn.z;
                m[j * n + k] = nn.z;
            }
        }
        // Composite inertia into the parent frame: rotate, then move the
        // reference point by r. With h = E h_c (not including m r) and
        // k = h + m r / 2, the shift −[r][h] − [h][r] − m[r][r] is
        // −(k rᵀ + r kᵀ) + 2 (r·k) 1.
        let hr = x.up(&ch);
        let k = hr + r * (0.5 * cm);
        let rk2 = 2.0 * r.dot(&k);
        let mut ir = ci.rotated(&x);
        ir.xx += rk2 - 2.0 * k.x * r.x;
        ir.yy += rk2 - 2.0 * k.y * r.y;
        ir.zz += rk2 - 2.0 * k.z * r.z;
        ir.xy -= k.x * r.y + r.x * k.y;
        ir.xz -= k.x * r.z + r.x * k.z;
        ir.yz -= k.y * r.z + r.y * k.z;
        let p = &mut links[j];
        p.sa.add(&ir);
        p.ch += hr + r * cm;
        p.cm += cm;
    }
}

/// Forward kinematics into `data.pose` and `data.link_poses` (see
/// `kinematics::forward_kinematics`). The world rotation is updated as
/// `R ← R·Rx(α)·Rz(θ)`, two planar rotations of column pairs, instead of
/// forming `E` and a 3×3 product.
#[inline(always)]
pub(crate) fn forward_kinematics_core(model: &Model, data: &mut Data, q: &[f64]) {
    let bodies = &model.bodies[..];
    let n = bodies.len();
    let links = &mut data.links[..n];
    let poses = &mut data.link_poses[..n];
    angles(bodies, links, q);
    let mut rot = model.root_rot;
    let mut pos = V3::zeros();
    for ((b, l), pose) in bodies.iter().zip(links.iter()).zip(poses.iter_mut()) {
        pos += rot * b.trans;
        let (r0, r1, r2) = (rot.column(0).into_owned(), rot.column(1), rot.column(2));
        let (ca, sa) = (b.rx.ca, b.rx.sa);
        let x1 = r1 * ca + r2 * sa;
        let x2 = r2 * ca - r1 * sa;
        let y0 = r0 * l.c + x1 * l.s;
        let y1 = x1 * l.c - r0 * l.s;
        rot = nalgebra::Matrix3::from_columns(&[y0, y1, x2]);
        *pose = homogeneous(&(rot * b.to_link_rot), &(pos + rot * b.to_link_trans));
    }
    pos += rot * model.tail_trans;
    rot *= model.tail_rot;
    data.pose = homogeneous(&rot, &pos);
}

/// The three ABA passes into `data.qdd` (see `aba::aba_core`).
/// Articulated inertias are `[[A, B], [Bᵀ, C]]` with `A`, `C` in
/// `LinkWork::{sa, sc}` and `B` in `LinkWork::bm`.
#[inline(always)]
pub(crate) fn aba_core(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], tau: &[f64]) {
    let bodies = &model.bodies[..];
    let n = bodies.len();
    let links = &mut data.links[..n];
    let (q, qd, tau, qdd) = (&q[..n], &qd[..n], &tau[..n], &mut data.qdd[..n]);
    angles(bodies, links, q);

    // Pass 1, base to tip: velocities, c = v × S q̇ (z component 0, so only
    // x and y are used later), bias forces, rigid inertias.
    let mut pw = V3::zeros();
    let mut pv = V3::zeros();
    for i in 0..n {
        let b = &bodies[i];
        let l = &mut links[i];
        let x = xf(b, l);
        let r = b.trans;
        let mut w = x.down(&pw);
        let v = x.down(&(pv + pw.cross(&r)));
        let qdi = qd[i];
        l.cw = V3::new(w.y * qdi, -w.x * qdi, 0.0);
        l.cv = V3::new(v.y * qdi, -v.x * qdi, 0.0);
        w.z += qdi;
        let n0 = b.ibar * w + b.h.cross(&v);
        let f0 = v * b.mass - b.h.cross(&w);
        l.n = w.cross(&n0) + v.cross(&f0);
        l.f = w.cross(&f0);
        l.sa = Sym3::from_matrix(&b.ibar);
        // B = [h]: n = Ī ω + h × v.
        let h = b.h;
        l.bm = [[0.0, -h.z, h.y], [h.z, 0.0, -h.x], [-h.y, h.x, 0.0]];
        l.sc = Sym3::diag(b.mass);
        pw = w;
        pv = v;
    }

    // Pass 2, tip to base.
    for i in (0..n).rev() {
        let b = &bodies[i];
        let l = &mut links[i];
        let (a0, b0, c0) = (&l.sa, &l.bm, &l.sc);
        // U = Iᴬ e_z = (A e_z, Bᵀ e_z), D = U_z + armature, u = τ − τ_f − pᴬ_z.
        let un = V3::new(a0.xz, a0.yz, a0.zz);
        let uf = V3::new(b0[2][0], b0[2][1], b0[2][2]);
        let dinv = 1.0 / (a0.zz + b.armature);
        let u = tau[i] - friction(b, model.coulomb_law, qd[i]) - l.n.z;
        l.un = un;
        l.uf = uf;
        l.dinv = dinv;
        l.u = u;
        if i == 0 {
            break;
        }
        // Iᵃ = Iᴬ − U Uᵀ / D.
        let und = un * dinv;
        let ufd = uf * dinv;
        let aa = a0.sub_outer(&un, &und);
        let ca = c0.sub_outer(&uf, &ufd);
        let mut ba = *b0;
        for (row, ui) in ba.iter_mut().zip([un.x, un.y, un.z]) {
            row[0] -= ui * ufd.x;
            row[1] -= ui * ufd.y;
            row[2] -= ui * ufd.z;
        }
        // pᵃ = pᴬ + Iᵃ c + U u / D, with c_z = 0.
        let (cw, cv) = (l.cw, l.cv);
        let bcv = V3::new(
            ba[0][0] * cv.x + ba[0][1] * cv.y,
            ba[1][0] * cv.x + ba[1][1] * cv.y,
            ba[2][0] * cv.x + ba[2][1] * cv.y,
        );
        let btcw = V3::new(
            ba[0][0] * cw.x + ba[1][0] * cw.y,
            ba[0][1] * cw.x + ba[1][1] * cw.y,
            ba[0][2] * cw.x + ba[1][2] * cw.y,
        );
        let pn = l.n + aa.mul_xy(cw.x, cw.y) + bcv + und * u;
        let pf = l.f + btcw + ca.mul_xy(cv.x, cv.y) + ufd * u;

        // Into the parent frame: rotate every block, then shift by r:
        // A' = A − B[r] − (B[r])ᵀ − [r]C[r], B' = B + [r]C, C' = C.
        let x = xf(b, l);
        let r = b.trans;
        let a1 = aa.rotated(&x);
        let c1 = ca.rotated(&x);
        let mut b1 = ba;
        x.sandwich(&mut b1);
        // M = B[r]: row i of M is (row i of B) × r.
        let row = |m: &M3, i: usize| V3::new(m[i][0], m[i][1], m[i][2]);
        let m0 = row(&b1, 0).cross(&r);
        let m1 = row(&b1, 1).cross(&r);
        let m2 = row(&b1, 2).cross(&r);
        // K = [r]C: column j of K is r × (column j of C).
        let k0 = r.cross(&V3::new(c1.xx, c1.xy, c1.xz));
        let k1 = r.cross(&V3::new(c1.xy, c1.yy, c1.yz));
        let k2 = r.cross(&V3::new(c1.xz, c1.yz, c1.zz));
        // [r]C[r] = K[r]: row i of it is (row i of K) × r; symmetric.
        let kr0 = V3::new(k0.x, k1.x, k2.x).cross(&r);
        let kr1 = V3::new(k0.y, k1.y, k2.y).cross(&r);
        let kr2z = k0.z * r.y - k1.z * r.x;
        let a2 = Sym3 {
            xx: a1.xx - 2.0 * m0.x - kr0.x,
            yy: a1.yy - 2.0 * m1.y - kr1.y,
            zz: a1.zz - 2.0 * m2.z - kr2z,
            xy: a1.xy - m0.y - m1.x - kr0.y,
            xz: a1.xz - m0.z - m2.x - kr0.z,
            yz: a1.yz - m1.z - m2.y - kr1.z,
        };
        let fp = x.up(&pf);
        let np = x.up(&pn) + r.cross(&fp);
        let p = &mut links[i - 1];
        p.sa.add(&a2);
        p.sc.add(&c1);
        for (j, kj) in [k0, k1, k2].iter().enumerate() {
            p.bm[0][j] += b1[0][j] + kj.x;
            p.bm[1][j] += b1[1][j] + kj.y;
            p.bm[2][j] += b1[2][j] + kj.z;
        }
        p.n += np;
        p.f += fp;
    }

    // Pass 3, base to tip: accelerations; the base accelerates at −g.
    let mut pwd = V3::zeros();
    let mut pa = -model.gravity;
    for i in 0..n {
        let l = &links[i];
        let x = xf(&bodies[i], l);
        let r = bodies[i].trans;
        let mut wd = x.down(&pwd);
        let mut a = x.down(&(pa + pwd.cross(&r)));
        wd.x += l.cw.x;
        wd.y += l.cw.y;
        a.x += l.cv.x;
        a.y += l.cv.y;
        let qddi = (l.u - l.un.dot(&wd) - l.uf.dot(&a)) * l.dinv;
        wd.z += qddi;
        qdd[i] = qddi;
        pwd = wd;
        pa = a;
    }
}

#[cfg(test)]
mod tests {
    //! The fast path against the general one on the built-in arms (both DH
    //! conventions, a base rotation, offsets) at pseudo-random states.
    use super::*;
    use crate::models;

    fn close(a: &[f64], b: &[f64], what: &str) {
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 1e-10 * (1.0 + y.abs()),
                "{what}: {a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn fast_path_matches_general_path() {
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
        };
        // The UR5 from URDF: general joint origins and axes, put into the
        // fast form by turning each joint frame about its axis.
        let ur5 = crate::urdf::load_str(
            include_str!("../../tests/fixtures/ur5.urdf"),
            "ur5.urdf",
            &crate::urdf::UrdfOptions::default(),
        )
        .unwrap();
        let panda = crate::urdf::load_str(
            include_str!("../../tests/fixtures/panda_like.urdf"),
            "panda_like.urdf",
            &crate::urdf::UrdfOptions {
                tip: Some("panda_hand".into()),
                rigid: false,
            },
        )
        .unwrap();
        for m in [
            models::puma560(),
            models::puma560_akb(),
            models::puma560_akb_mapped(),
            ur5,
            panda,
        ] {
            assert!(all_rx(&m), "{} should take the fast path", m.name());
            let mut d1 = Data::new(&m);
            let mut d2 = Data::new(&m);
            for _ in 0..50 {
                let n = m.dof();
                let q: Vec<f64> = (0..n).map(|_| rnd()).collect();
                let qd: Vec<f64> = (0..n).map(|_| rnd()).collect();
                let x: Vec<f64> = (0..n).map(|_| rnd()).collect();
                for (vel, acc, g) in [
                    (true, true, true),
                    (true, false, true),
                    (true, false, false),
                    (false, false, true),
                ] {
                    let qd_ = vel.then_some(&qd[..]);
                    let x_ = acc.then_some(&x[..]);
                    rnea_core(&m, &mut d1, &q, qd_, x_, g);
                    super::super::rnea::rnea_core_general(&m, &mut d2, &q, qd_, x_, g);
                    close(&d1.tau, &d2.tau, "rnea");
                }
                crba_core(&m, &mut d1, &q);
                super::super::crba::crba_core_general(&m, &mut d2, &q);
                close(d1.mass.as_slice(), d2.mass.as_slice(), "crba");
                aba_core(&m, &mut d1, &q, &qd, &x);
                super::super::aba::aba_core_general(&m, &mut d2, &q, &qd, &x);
                close(&d1.qdd, &d2.qdd, "aba");
                forward_kinematics_core(&m, &mut d1, &q);
                let mut p2 = m.root_rot;
                let mut t2 = V3::zeros();
                for (i, b) in m.bodies.iter().enumerate() {
                    let (r, t) = super::super::joint_transform(b, q[i]);
                    t2 += p2 * t;
                    p2 *= r;
                    let want = homogeneous(&(p2 * b.to_link_rot), &(t2 + p2 * b.to_link_trans));
                    close(d1.link_poses[i].as_slice(), want.as_slice(), "fk");
                }
            }
        }
    }
}
