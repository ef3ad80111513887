// POV-Ray 3.7 twin of scenes/focal_balls.ron (render: povray +Ifocal_balls.pov +W640 +H480 -A +WT2 -D)
// POV-Ray's lens radius is a quarter of its aperture: aperture 0.6 is Kinescope's 0.15.
#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 5 adc_bailout 0.0039216 }
camera { location <0, 2.2, 7.5> look_at <0, 0.8, 0> right -x*image_width/image_height angle 70 aperture 0.6 blur_samples 64 focal_point <0, 0.8, -0.6> confidence 0.99999 variance 0 }
background { rgb <0.5, 0.6, 0.8> }
light_source { <-2.5, 5, 3> rgb 1.0 }
plane { y, 0 pigment { checker rgb 0.1, rgb 0.85 } finish { diffuse 0.8 ambient 0.05 } }
#declare Chrome = finish { reflection 0.9 specular 0.6 ambient 0 }
sphere { <-3.6, 0.6, 2.4>, 0.6 pigment { rgb <0.9, 0.3, 0.2> } finish { specular 0.3 ambient 0.05 } }
sphere { <-2.4, 0.7, 1.4>, 0.7 pigment { rgb 0.02 } finish { Chrome } }
sphere { <-1.2, 0.6, 0.4>, 0.6 pigment { rgb <0.1, 0.6, 0.55> } finish { specular 0.3 ambient 0.05 } }
sphere { <0, 0.8, -0.6>, 0.8 pigment { rgbf <1, 1, 1, 1> } finish { specular 0.6 reflection { 0.0, 1.0 fresnel on } ambient 0 } interior { ior 1.5 } }
sphere { <1.2, 0.6, -1.6>, 0.6 pigment { rgb <0.8, 0.6, 0.15> } finish { specular 0.5 ambient 0.05 } }
sphere { <2.4, 0.7, -2.6>, 0.7 pigment { rgb 0.02 } finish { Chrome } }
sphere { <3.6, 0.6, -3.6>, 0.6 pigment { rgb <0.9, 0.3, 0.2> } finish { specular 0.3 ambient 0.05 } }
