//! Forward kinematics.

use nalgebra::{Matrix4, Vector3};

use super::{check_q, placements};
use crate::data::Data;
use crate::error::Result;
use crate::model::{homogeneous, Model};

/// Forward kinematics: the tool pose `⁰T_tool(q) = base · Πᵢ ᵢ₋₁Tᵢ(qᵢ) ·
/// tool` as a homogeneous 4×4 (rotation, translation in m), world ← tool.
/// Also stores the world pose of every link frame
/// ([`Data::link_poses`]). `q` len `model.dof()`.
pub fn forward_kinematics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a Matrix4<f64>> {
    check_q(model, data, q)?;
    if super::revolute::all_rx(model) {
        super::revolute::forward_kinematics_core(model, data, q);
        return Ok(&data.pose);
    }
    placements(model, &mut data.links, q);
    let mut rot = model.root_rot;
    let mut pos = Vector3::zeros();
    for (i, (l, b)) in data.links.iter().zip(&model.bodies).enumerate() {
        pos += rot * l.trans;
        rot *= l.rot;
        data.link_poses[i] = homogeneous(&(rot * b.to_link_rot), &(pos + rot * b.to_link_trans));
    }
    pos += rot * model.tail_trans;
    rot *= model.tail_rot;
    data.pose = homogeneous(&rot, &pos);
    Ok(&data.pose)
}
