//! Object models: the shipped convex parts, scaled to metres, as one rapier
//! compound shape (for physics and queries) plus the same triangles (for
//! the rasteriser), so that what is seen is exactly what collides.

use crate::catalog::{BOWL_HULLS, LETTERS};
use crate::config::SimSettings;
use crate::error::SimError;
use crate::mesh::parse_hulls;
use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::SharedShape;
use std::sync::Arc;

/// One convex part in the body frame, metres.
#[derive(Debug, Clone)]
pub struct Part {
    /// Hull vertices.
    pub vertices: Vec<Vector>,
    /// Hull triangles with outward normals.
    pub triangles: Vec<[u32; 3]>,
}

/// A letter or the bowl, ready to be put in a world.
#[derive(Clone)]
pub struct ObjectModel {
    /// The letter name or `"bowl"`.
    pub name: &'static str,
    /// The convex parts (body frame).
    pub parts: Vec<Part>,
    /// The compound collider shape made of `parts`.
    pub shape: SharedShape,
    /// Half extents of the body-frame bounding box.
    pub half_extents: Vector,
    /// Lowest z of the model in its body frame.
    pub z_min: f32,
    /// Largest distance of any vertex from the body's z axis (footprint radius).
    pub radius_xy: f32,
}

impl std::fmt::Debug for ObjectModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObjectModel")
            .field("name", &self.name)
            .field("parts", &self.parts.len())
            .field("half_extents", &self.half_extents)
            .finish()
    }
}

impl ObjectModel {
    /// Builds a model from hull text, scaling every vertex by `scale`.
    pub fn from_hulls(
        name: &'static str,
        text: &str,
        scale: Vector,
    ) -> Result<ObjectModel, SimError> {
        let raw = parse_hulls(text)?;
        let mut parts = Vec::with_capacity(raw.len());
        let mut compound = Vec::with_capacity(raw.len());
        let mut lo = Vector::splat(f32::MAX);
        let mut hi = Vector::splat(f32::MIN);
        let mut radius_xy = 0.0f32;
        for p in raw {
            let vertices: Vec<Vector> = p
                .vertices
                .iter()
                .map(|v| Vector::new(v[0], v[1], v[2]) * scale)
                .collect();
            for v in &vertices {
                lo = lo.min(*v);
                hi = hi.max(*v);
                radius_xy = radius_xy.max((v.x * v.x + v.y * v.y).sqrt());
            }
            let shape = SharedShape::convex_mesh(vertices.clone(), &p.triangles)
                .or_else(|| SharedShape::convex_hull(&vertices))
                .ok_or_else(|| SimError::Asset(format!("a convex part of {name} is degenerate")))?;
            compound.push((Pose::IDENTITY, shape));
            parts.push(Part {
                vertices,
                triangles: p.triangles,
            });
        }
        Ok(ObjectModel {
            name,
            parts,
            shape: SharedShape::compound(compound),
            half_extents: (hi - lo) * 0.5,
            z_min: lo.z,
            radius_xy,
        })
    }
}

/// All models a scene may use, built once per configuration and shared by
/// every reset (no decomposition or hull work happens at reset).
#[derive(Debug, Clone)]
pub struct Models {
    /// Every letter of the catalogue, in catalogue order.
    pub letters: Vec<Arc<ObjectModel>>,
    /// The bowl.
    pub bowl: Arc<ObjectModel>,
}

impl Models {
    /// Builds the models at the scales of `settings`.
    pub fn build(settings: &SimSettings) -> Result<Models, SimError> {
        let ls = Vector::new(
            settings.letter_scale,
            settings.letter_scale,
            settings.letter_thickness_scale,
        );
        let letters = LETTERS
            .iter()
            .map(|l| ObjectModel::from_hulls(l.name, l.hulls, ls).map(Arc::new))
            .collect::<Result<Vec<_>, _>>()?;
        let b = settings.bowl_scale;
        let bowl = Arc::new(ObjectModel::from_hulls(
            "bowl",
            BOWL_HULLS,
            Vector::new(b[0], b[1], b[2]),
        )?);
        Ok(Models { letters, bowl })
    }

    /// The model of a letter by name.
    pub fn letter(&self, name: &str) -> Option<&Arc<ObjectModel>> {
        self.letters.iter().find(|m| m.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_models_have_the_documented_size() {
        let m = Models::build(&SimSettings::default()).unwrap();
        let o = m.letter("O").unwrap();
        // 20 mesh units × 0.003 = 6 cm across, 20 × 0.001 = 2 cm thick.
        assert!(
            (o.half_extents.x - 0.03).abs() < 1e-3,
            "{:?}",
            o.half_extents
        );
        assert!((o.half_extents.z - 0.01).abs() < 1e-4);
        assert!(o.parts.len() >= 4, "the O is a ring of convex parts");
        // The bowl is centred and about 11.5 cm wide, 3.5 cm tall, standing on z = 0.
        let b = &m.bowl;
        assert!(
            (b.half_extents.x * 2.0 - 0.115).abs() < 0.003,
            "{:?}",
            b.half_extents
        );
        assert!((b.half_extents.z * 2.0 - 0.035).abs() < 0.002);
        assert!(b.z_min.abs() < 1e-6);
        assert_eq!(b.parts.len(), 14);
    }
}
