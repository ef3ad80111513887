//! The world-space surface at a hit: the shape's object-space surface (point, normals,
//! uv and tangents) taken to world space at the ray's time, normals by the inverse
//! transpose.

use super::{Geometry, LeafShape, Placed, PrimQuery, SceneHit};
use crate::geometry::LocalSurface;
use crate::math::{Affine3A, Mat3A, Ray, Vec2, Vec3A};

/// The surface at a hit, in world space.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Hit point.
    pub p: Vec3A,
    /// Unit geometric normal (outward / front).
    pub n_geom: Vec3A,
    /// Unit shading normal.
    pub n_shading: Vec3A,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Hit point in object space (for solid textures).
    pub p_object: Vec3A,
    /// World-space derivative of the point along `u`.
    pub dpdu: Vec3A,
    /// World-space derivative of the point along `v`.
    pub dpdv: Vec3A,
    /// An authored world-space tangent with its handedness in `w`, or zero.
    pub tangent: glam::Vec4,
    /// Takes object-space normals and gradients to world space (inverse transpose).
    pub normal_to_world: Mat3A,
    /// Material index.
    pub material: u32,
    /// How fast the normal turns along the surface (one over the radius of curvature, in
    /// object units; 0 where flat or where the shape does not say): for the spread of
    /// reflected ray differentials.
    pub curvature: f32,
}

impl Geometry {
    /// The world-space surface at a hit of `r`.
    #[inline]
    pub fn surface(&self, r: &Ray, hit: &SceneHit) -> Surface {
        self.surface_for(r, hit, true)
    }

    /// The world-space surface at a hit of `r`; without `detail`, texture coordinates and
    /// their derivatives may be left at zero where they cost extra (for materials that
    /// read neither, see [`Material::reads_uv`](crate::shading::Material::reads_uv)).
    #[inline(always)]
    pub fn surface_for(&self, r: &Ray, hit: &SceneHit, detail: bool) -> Surface {
        /// The object-space surface with the matrices of the primitive at the ray's time.
        struct At<'a>(&'a Ray, &'a SceneHit, bool);
        impl PrimQuery<'_> for At<'_> {
            type Out = (LocalSurface, Affine3A, Affine3A, u32, f32);
            #[inline(always)]
            fn run<S: LeafShape>(self, p: &Placed<S>) -> Self::Out {
                let At(r, hit, detail) = self;
                let (object_from_world, world_from_object) = p.placement.matrices(r.time);
                let o = object_from_world.transform_point3a(r.origin);
                let d = object_from_world.transform_vector3a(r.dir);
                let s = p.shape.surface(o, d, &hit.local, detail);
                (
                    s,
                    object_from_world,
                    world_from_object,
                    p.material,
                    p.shape.curvature(),
                )
            }
        }
        let (s, object_from_world, world_from_object, material, curvature) =
            self.on_prim(hit.prim, At(r, hit, detail));

        let normal_matrix = object_from_world.matrix3.transpose();
        let n_geom = (normal_matrix * s.n_geom).normalize();
        Surface {
            p: world_from_object.transform_point3a(s.p),
            n_geom,
            n_shading: if s.n_shading == s.n_geom {
                n_geom
            } else {
                (normal_matrix * s.n_shading).normalize()
            },
            uv: s.uv,
            p_object: s.p,
            dpdu: world_from_object.transform_vector3a(s.dpdu),
            dpdv: world_from_object.transform_vector3a(s.dpdv),
            tangent: if s.tangent.w == 0.0 {
                glam::Vec4::ZERO
            } else {
                world_from_object
                    .transform_vector3a(Vec3A::from(s.tangent.truncate()))
                    .extend(s.tangent.w)
            },
            normal_to_world: normal_matrix,
            material,
            curvature,
        }
    }
}
