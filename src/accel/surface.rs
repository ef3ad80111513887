//! The world-space surface at a hit: the shape's object-space surface (point, normals,
//! uv and tangents) taken to world space at the ray's time, normals by the inverse
//! transpose.

use super::{Geometry, LeafShape, Placed, PrimQuery, SceneHit};
use crate::geometry::LocalSurface;
use crate::math::{Affine3A, Mat3A, Ray, Vec2, Vec3A, Vec4};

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
        let plane = (hit.prim as usize).checked_sub(self.leaves.len());
        if let Some(Some(still)) = plane.map(|i| &self.still_planes[i]) {
            return still.surface(r, hit);
        }
        self.placed_surface(r, hit, detail)
    }

    /// [`Geometry::surface_for`] from the primitive's placement at the ray's time, for
    /// every kind of primitive.
    #[inline(always)]
    fn placed_surface(&self, r: &Ray, hit: &SceneHit, detail: bool) -> Surface {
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

/// The surfaces of four rays' hits on one unmoving plane, lane by lane (lanes as rays),
/// made by [`Geometry::still_plane_surfaces`]: the parts of what
/// [`Geometry::surface_for`] gives for each that shading a plane reads, with the same
/// float operations in the same order per lane, so the same bits (on x86-64, whose glam
/// backend the one-ray path's operations are matched to). The parts every hit shares
/// are kept once; the normal matrix, tangent and curvature, which a plane's shading does
/// not read, are left out.
#[derive(Clone, Copy, Debug)]
pub struct Surfaces4 {
    /// The rays' origins per axis.
    pub o: [Vec4; 3],
    /// The rays' directions per axis.
    pub d: [Vec4; 3],
    /// Hit points per axis.
    pub p: [Vec4; 3],
    /// Hit points in object space per axis.
    pub p_object: [Vec4; 3],
    /// Texture coordinates (u, v).
    pub uv: [Vec4; 2],
    /// Unit geometric (and shading) normal.
    pub n_geom: Vec3A,
    /// World-space derivative of the point along `u`.
    pub dpdu: Vec3A,
    /// World-space derivative of the point along `v`.
    pub dpdv: Vec3A,
    /// Material index.
    pub material: u32,
}

impl Geometry {
    /// The surfaces of the hits `hits` of rays `rays` in lanes, if all four rays hit the
    /// same unmoving plane and `accept` takes its material (`None` otherwise, cheaply:
    /// shade them one by one).
    #[inline]
    pub fn still_plane_surfaces(
        &self,
        rays: &[Ray; 4],
        hits: &[Option<SceneHit>; 4],
        accept: impl Fn(u32) -> bool,
    ) -> Option<Surfaces4> {
        let prim = hits[0].as_ref()?.prim;
        let i = (prim as usize).checked_sub(self.leaves.len())?;
        if hits[1..]
            .iter()
            .any(|h| h.as_ref().map(|h| h.prim) != Some(prim))
        {
            return None;
        }
        let still = self.still_planes[i].as_ref()?;
        if !accept(still.material) {
            return None;
        }
        let o = crate::math::to_lanes3(rays.map(|r| r.origin));
        let d = crate::math::to_lanes3(rays.map(|r| r.dir));
        // (Every lane hit: checked above.)
        let t = Vec4::from_array(hits.map(|h| h.map_or(0.0, |h| h.local.t)));
        Some(still.surfaces4(o, d, t))
    }
}

/// An unmoving plane's surface parts that are the same at every hit, computed once per
/// frame as `Geometry::placed_surface` computes them per hit (its inverse transform, its
/// tangent frame, its world normal and tangents), so that its surfaces come out the same
/// bit for bit, cheaper: most of the floor of a typical scene is shaded here.
#[derive(Clone, Copy, Debug)]
pub(super) struct StillPlane {
    /// The world equation ([`plane::world_equation`](crate::geometry::plane::world_equation)).
    pub(super) eq: glam::Vec4,
    object_from_world: Affine3A,
    world_from_object: Affine3A,
    normal_to_world: Mat3A,
    /// Object-space unit normal and tangent frame.
    n: Vec3A,
    frame: (Vec3A, Vec3A),
    /// World unit normal and tangents.
    n_geom: Vec3A,
    dpdu: Vec3A,
    dpdv: Vec3A,
    material: u32,
}

impl StillPlane {
    /// The parts of plane `p` if it does not move.
    pub(super) fn of(p: &Placed<Vec3A>) -> Option<StillPlane> {
        // (A child placement counts as moving.)
        if p.placement.is_moving() {
            return None;
        }
        let (object_from_world, world_from_object) = p.placement.matrices(0.0);
        let normal_to_world = object_from_world.matrix3.transpose();
        let frame = crate::math::orthonormal_basis(p.shape);
        Some(StillPlane {
            eq: crate::geometry::plane::world_equation(&object_from_world, p.shape),
            object_from_world,
            world_from_object,
            normal_to_world,
            n: p.shape,
            frame,
            n_geom: (normal_to_world * p.shape).normalize(),
            dpdu: world_from_object.transform_vector3a(frame.0),
            dpdv: world_from_object.transform_vector3a(frame.1),
            material: p.material,
        })
    }

    /// [`StillPlane::surface`] of four rays in lanes (origins `o` and directions `d` per
    /// axis, hits at `t`): `plane::surface_in` and the transforms, lane by lane.
    #[inline(always)]
    fn surfaces4(&self, world_o: [Vec4; 3], world_d: [Vec4; 3], t: Vec4) -> Surfaces4 {
        let (o, d) = crate::math::transform_lanes(&self.object_from_world, &world_o, &world_d);
        let p = [0, 1, 2].map(|a| o[a] + d[a] * t);
        let n = crate::math::splat3(self.n);
        let along = crate::math::dot4(n, p);
        let p = [0, 1, 2].map(|a| p[a] - n[a] * along);
        let (tu, tv) = (self.frame.0.to_array(), self.frame.1.to_array());
        let uv = [tu, tv].map(|f| crate::math::dot4(p, f.map(Vec4::splat)));
        Surfaces4 {
            o: world_o,
            d: world_d,
            p: crate::math::transform_points_lanes(&self.world_from_object, &p),
            p_object: p,
            uv,
            n_geom: self.n_geom,
            dpdu: self.dpdu,
            dpdv: self.dpdv,
            material: self.material,
        }
    }

    /// The world-space surface at hit `hit` of ray `r`.
    #[inline(always)]
    fn surface(&self, r: &Ray, hit: &SceneHit) -> Surface {
        let o = self.object_from_world.transform_point3a(r.origin);
        let d = self.object_from_world.transform_vector3a(r.dir);
        let s = crate::geometry::plane::surface_in(o, d, self.n, self.frame, &hit.local);
        Surface {
            p: self.world_from_object.transform_point3a(s.p),
            n_geom: self.n_geom,
            n_shading: self.n_geom,
            uv: s.uv,
            p_object: s.p,
            dpdu: self.dpdu,
            dpdv: self.dpdv,
            tangent: glam::Vec4::ZERO,
            normal_to_world: self.normal_to_world,
            material: self.material,
            curvature: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::Instance;
    use crate::geometry::Shape;
    use crate::motion::Placement;
    use crate::transform::Transform;
    use glam::{Quat, Vec3};

    /// A still plane's kept parts give the surface that its placement gives, bit for
    /// bit, under a rotation, an uneven scale and a translation, for rays from both
    /// sides; a moving plane keeps nothing.
    #[test]
    fn still_planes_keep_their_surfaces_bit_for_bit() {
        let t = Transform {
            translation: Vec3::new(0.3, 2.0, -1.7),
            rotation: Quat::from_euler(glam::EulerRot::YXZ, 0.4, 0.3, -0.2),
            scale: Vec3::new(3.0, 0.5, 2.0),
        };
        let plane = |placement| Instance {
            shape: Shape::Plane {
                normal: Vec3::new(0.2, 1.0, -0.1).normalize(),
            },
            placement,
            material: 0,
            object: 1,
        };
        let geom = Geometry::build(vec![], &[], vec![plane(Placement::fixed(&t))]);
        assert!(geom.still_planes[0].is_some());
        let mut rng = fastrand::Rng::with_seed(12345);
        let mut next = move || rng.f32() * 2.0 - 1.0;
        let mut hits = 0;
        for _ in 0..500 {
            let o = Vec3A::new(next() * 20.0, next() * 20.0, next() * 20.0);
            let d = Vec3A::new(next(), next(), next());
            let r = Ray::new(o, d, 0.0);
            let Some(hit) = geom.intersect(&r) else {
                continue;
            };
            hits += 1;
            let (kept, placed) = (geom.surface(&r, &hit), geom.placed_surface(&r, &hit, true));
            assert_eq!(format!("{kept:?}"), format!("{placed:?}"), "{r:?}");
        }
        assert!(hits > 100, "{hits} hits");
        let moving = Placement::moving(
            &t,
            &crate::motion::Motion {
                velocity: Vec3::X,
                ..Default::default()
            },
        );
        let geom = Geometry::build(vec![], &[], vec![plane(moving)]);
        assert!(geom.still_planes[0].is_none());
    }
}
