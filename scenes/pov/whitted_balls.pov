// POV-Ray 3.7 twin of scenes/whitted_balls.ron (render: povray +Iwhitted_balls.pov +W640 +H480 +A0.0 +AM1 +R2 -J +WT2 -D)
#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 5 adc_bailout 0.0039216 }
camera { location <0, 2.2, 7.5> look_at <0, 0.8, 0> right -x*image_width/image_height angle 70 }
background { rgb <0.5, 0.6, 0.8> }
light_source { <-2.5, 5, 3> rgb 1.0 }
light_source { <3, 4, 5> rgb 0.5 }
plane { y, 0 pigment { checker rgb 0.1, rgb 0.85 } finish { diffuse 0.8 ambient 0.05 } }
sphere { <-1.3, 1, -0.6>, 1 pigment { rgb 0.02 } finish { reflection 0.9 specular 0.6 ambient 0 } }
sphere { <1.1, 0.8, 0.9>, 0.8 pigment { rgbf <1, 1, 1, 1> } finish { specular 0.6 reflection { 0.0, 1.0 fresnel on } ambient 0 } interior { ior 1.5 } }
sphere { <-3.2, 0.55, -2.0>, 0.55 pigment { rgb <0.9, 0.3, 0.2> } finish { specular 0.3 ambient 0.05 } }
box { <-0.4, 0, -0.4>, <0.4, 0.8, 0.4> rotate <0, 30, 0> translate <0.1, 0, -2.2> pigment { rgb <0.9, 0.3, 0.2> } }
