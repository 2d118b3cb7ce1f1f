# Duplo brick catalog. Brick types are data: adding a type here needs no code change.
#
# A type `brick_NxM` has N studs along its local x axis and M along its local y axis
# (brick_4x2 at yaw 0 is 4 studs long along x). Units are SI: metres, kilograms.
# `mesh` names the LDraw part (../shared/external/ldraw-duplo-parts/parts/) of the same
# footprint; where the LDraw part is the other way round (2x4 vs 4x2) the pose differs by a
# quarter turn about z, recorded as `mesh_yaw_deg`.
stud_pitch_m: 0.016
layer_height_m: 0.0192

# The Duplo palette: colour names with their nominal sRGB values (0-255).
colors:
  red: [200, 16, 46]
  blue: [0, 87, 168]
  green: [35, 120, 65]
  yellow: [250, 200, 10]
  white: [244, 244, 244]
  orange: [254, 138, 24]
  lime: [165, 202, 24]
  black: [27, 42, 52]

types:
  brick_2x2:
    studs: [2, 2]
    height_m: 0.0192
    mass_kg: 0.0122
    colors: [red, blue, green, yellow, white, orange, lime, black]
    mesh: 3437.dat
  brick_2x4:
    studs: [2, 4]
    height_m: 0.0192
    mass_kg: 0.0231
    colors: [red, blue, green, yellow, white, orange, lime, black]
    mesh: 3011.dat
    mesh_yaw_deg: 90
  brick_4x2:
    studs: [4, 2]
    height_m: 0.0192
    mass_kg: 0.0231
    colors: [red, blue, green, yellow, white, orange, lime, black]
    mesh: 3011.dat
  brick_1x2:
    studs: [1, 2]
    height_m: 0.0192
    mass_kg: 0.0068
    colors: [red, blue, green, yellow, white]
    # No single-height Duplo 1x2 in the LDraw set (4066b is 1x2x2): no mesh yet.
  brick_2x3:
    studs: [2, 3]
    height_m: 0.0192
    mass_kg: 0.0176
    colors: [red, blue, green, yellow, white, orange]
    mesh: 87084.dat
