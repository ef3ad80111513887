#!/usr/bin/env python3
"""Writes the larger POV-Ray comparison scenes as twins: a Kinescope .ron and a POV-Ray 3.7
.pov with the same geometry, materials, lights and samples.

    python3 scenes/pov/generate.py OUT_DIR

- spheres_10k: ten thousand spheres (a quarter of them mirrors) on a floor under a point
  light, 640x480, one eye ray per pixel.
- animation: the classic Whitted balls (mirror, glass, coral) rolling for 24 frames at
  24 fps under a point light, shutter closed (POV-Ray 3.7 has no motion blur), 640x480.

Render and time (2 threads):
    povray +IOUT/spheres_10k.pov +W640 +H480 -A +WT2 -D
    kinescope render OUT/spheres_10k.ron
    povray +IOUT/animation.pov +W640 +H480 -A +WT2 -D +KFI0 +KFF23 +KI0 +KF0.958333333
    kinescope render OUT/animation.ron

POV-Ray's coordinates are left-handed: both files use the same numbers, so its images
are mirrored in x. The generator is deterministic (its own xorshift, no library RNG).
"""

import os
import sys

HEADER_POV = """#version 3.7;
global_settings {{ assumed_gamma 1.0 max_trace_level {depth} adc_bailout 0.0039216 }}
camera {{ location <{cx}, {cy}, {cz}> look_at <{lx}, {ly}, {lz}> right -x*image_width/image_height angle {angle} }}
background {{ rgb <0.5, 0.6, 0.8> }}
"""


class Rng:
    def __init__(self, seed):
        self.s = (seed * 0x9E3779B97F4A7C15 | 1) & 0xFFFFFFFFFFFFFFFF

    def unit(self):
        s = self.s
        s ^= s >> 12
        s ^= (s << 25) & 0xFFFFFFFFFFFFFFFF
        s ^= s >> 27
        self.s = s
        return ((s * 0x2545F4914F6CDD1D) & 0xFFFFFFFFFFFFFFFF) / 2.0**64

    def range(self, lo, hi):
        return lo + (hi - lo) * self.unit()


def horizontal_angle(vfov_deg, aspect):
    """POV-Ray's `angle` is horizontal; Kinescope's `fov` is vertical."""
    import math

    h = 2.0 * math.degrees(math.atan(math.tan(math.radians(vfov_deg) / 2.0) * aspect))
    return round(h, 4)


COLOURS = [(0.8, 0.3, 0.2), (0.2, 0.6, 0.3), (0.2, 0.3, 0.8), (0.85, 0.85, 0.85)]


def spheres_10k(out):
    r = Rng(10_000)
    cam, look, vfov = (0.0, 6.0, 14.0), (0.0, 0.0, -6.0), 50.0
    ron_e, pov_e = [], []
    ron_e.append('(name: "floor", shape: Plane(), material: "floor")')
    pov_e.append(
        "plane { y, 0 pigment { checker rgb 0.85, rgb 0.1 } finish { diffuse 0.8 ambient 0.05 } }"
    )
    for i in range(10_000):
        x, z = r.range(-14.0, 14.0), r.range(-24.0, 6.0)
        rad = round(r.range(0.08, 0.25), 4)
        y = round(rad + r.range(0.0, 2.5), 4)
        x, z = round(x, 4), round(z, 4)
        m = i % 4
        ron_e.append(
            f'(name: "s{i}", shape: Sphere(radius: {rad}), material: "m{m}", '
            f"transform: (translate: ({x}, {y}, {z})))"
        )
        c = COLOURS[m]
        refl = "reflection 0.5 " if m == 3 else ""
        pov_e.append(
            f"sphere {{ <{x}, {y}, {z}>, {rad} pigment {{ rgb <{c[0]}, {c[1]}, {c[2]}> }} "
            f"finish {{ {refl}specular 0.3 ambient 0.05 }} }}"
        )
    mats = ['(name: "floor", diffuse: Checker(even: (0.85, 0.85, 0.85), odd: (0.1, 0.1, 0.1), size: 1.0))']
    for m, c in enumerate(COLOURS):
        mirror = ", mirror: (0.5, 0.5, 0.5)" if m == 3 else ""
        mats.append(
            f'(name: "m{m}", diffuse: Rgb({c[0]}, {c[1]}, {c[2]}), specular: 0.3, shininess: 40.0{mirror})'
        )
    ron = f"""// spheres_10k.ron: written by scenes/pov/generate.py (twin: spheres_10k.pov).
Scene(
    version: 1,
    render: (width: 640, height: 480, samples: 1, max_depth: 5, min_weight: 0.0039216, background: (0.5, 0.6, 0.8), ambient: (0.05, 0.05, 0.05)),
    camera: (position: {cam}, look_at: {look}, fov: {vfov}),
    materials: [
        {(","+chr(10)+"        ").join(mats)},
    ],
    lights: [Point(position: (-6.0, 12.0, 8.0), intensity: 300.0)],
    entities: [
        {(","+chr(10)+"        ").join(ron_e)},
    ],
)
"""
    pov = "// spheres_10k.pov: written by scenes/pov/generate.py (twin: spheres_10k.ron).\n"
    pov += HEADER_POV.format(
        depth=5, cx=cam[0], cy=cam[1], cz=cam[2], lx=look[0], ly=look[1], lz=look[2],
        angle=horizontal_angle(vfov, 640 / 480),
    )
    pov += "light_source { <-6, 12, 8> rgb 1.0 }\n" + "\n".join(pov_e) + "\n"
    write(out, "spheres_10k.ron", ron)
    write(out, "spheres_10k.pov", pov)


def animation(out):
    cam, look, vfov = (0.0, 2.2, 7.5), (0.0, 0.8, 0.0), 55.0
    ron = f"""// animation.ron: written by scenes/pov/generate.py (twin: animation.pov): the Whitted
// balls rolling for 24 frames (one second at 24 fps), shutter closed as in POV-Ray 3.7.
Scene(
    version: 1,
    render: (width: 640, height: 480, samples: 1, max_depth: 5, min_weight: 0.0039216, fps: 24.0, frames: (start: 0, end: 24), background: (0.5, 0.6, 0.8), ambient: (0.05, 0.05, 0.05)),
    camera: (position: {cam}, look_at: {look}, fov: {vfov}, shutter: (open: 0.0, close: 0.0)),
    materials: [
        (name: "floor", diffuse: Checker(even: (0.85, 0.85, 0.85), odd: (0.1, 0.1, 0.1), size: 1.0)),
        (name: "chrome", diffuse: Rgb(0.02, 0.02, 0.02), specular: 0.6, shininess: 200.0, mirror: (0.9, 0.9, 0.9)),
        (name: "glass", diffuse: Rgb(0.0, 0.0, 0.0), specular: 0.6, shininess: 300.0, transparency: 1.0, ior: 1.5),
        (name: "coral", diffuse: Rgb(0.9, 0.3, 0.2), specular: 0.3, shininess: 60.0),
    ],
    lights: [Point(position: (-2.5, 5.0, 3.0), intensity: 150.0)],
    entities: [
        (name: "floor", shape: Plane(), material: "floor"),
        (name: "mirror", shape: Sphere(radius: 1.0), material: "chrome", transform: (translate: (-1.3, 1.0, -0.6)), motion: (velocity: (1.5, 0.0, 0.0))),
        (name: "glass", shape: Sphere(radius: 0.8), material: "glass", transform: (translate: (1.1, 0.8, 0.9)), motion: (velocity: (-1.0, 0.0, 0.5))),
        (name: "coral", shape: Sphere(radius: 0.55), material: "coral", transform: (translate: (-3.2, 0.55, -2.0)), motion: (velocity: (0.0, 0.0, 2.0))),
        (name: "block", shape: Box(min: (-0.4, 0.0, -0.4), max: (0.4, 0.8, 0.4)), material: "coral", transform: (translate: (0.1, 0.0, -2.2), rotate: (0.0, 30.0, 0.0)), motion: (angular_velocity: (0.0, 90.0, 0.0))),
    ],
)
"""
    pov = "// animation.pov: written by scenes/pov/generate.py (twin: animation.ron); clock in seconds.\n"
    pov += HEADER_POV.format(
        depth=5, cx=cam[0], cy=cam[1], cz=cam[2], lx=look[0], ly=look[1], lz=look[2],
        angle=horizontal_angle(vfov, 640 / 480),
    )
    pov += """light_source { <-2.5, 5, 3> rgb 1.0 }
plane { y, 0 pigment { checker rgb 0.85, rgb 0.1 } finish { diffuse 0.8 ambient 0.05 } }
sphere { <-1.3 + 1.5 * clock, 1, -0.6>, 1 pigment { rgb 0.02 } finish { reflection 0.9 specular 0.6 ambient 0 } }
sphere { <1.1 - clock, 0.8, 0.9 + 0.5 * clock>, 0.8 pigment { rgbf <1, 1, 1, 1> } finish { specular 0.6 reflection { 0.0, 1.0 fresnel on } ambient 0 } interior { ior 1.5 } }
sphere { <-3.2, 0.55, -2.0 + 2 * clock>, 0.55 pigment { rgb <0.9, 0.3, 0.2> } finish { specular 0.3 ambient 0.05 } }
box { <-0.4, 0, -0.4>, <0.4, 0.8, 0.4> rotate <0, 30 + 90 * clock, 0> translate <0.1, 0, -2.2> pigment { rgb <0.9, 0.3, 0.2> } }
"""
    write(out, "animation.ron", ron)
    write(out, "animation.pov", pov)


def write(out, name, text):
    with open(os.path.join(out, name), "w") as f:
        f.write(text)


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    spheres_10k(out)
    animation(out)
