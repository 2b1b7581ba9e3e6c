# The corridor of the paper's experiment (section IV): a CARTIF corridor
# scanned from two robot positions 4 m apart along its axis. Corridor axis x,
# y to the left, z up, floor at z = 0. 18 planes are in view (floor, ceiling,
# both walls, the far wall, three door recesses, a cabinet); the wall behind
# the start station closes the model but is never seen by the forward-looking
# scanner. A fire extinguisher (free-form) hangs on the left wall.
envrecon_scene: 1
name: cartif_corridor
description: CARTIF corridor of the paper, two stations 4 m apart
# Textures (for the webcam) are procedural, so the embedded scene needs no
# files: posters on the long walls, tiles on the floor, plaster overhead.
materials:
  - {name: wall, reflectivity: 0.6, color: [0.86, 0.84, 0.78]}
  - name: wall_left
    reflectivity: 0.6
    color: [0.95, 0.93, 0.88]
    texture: {pattern: posters, seed: 11, pixels: [1024, 691], origin: [-0.5, 1.1, 2.7], u: [1, 0, 0], v: [0, 0, -1], size_m: [4, 2.7]}
  - name: wall_right
    reflectivity: 0.6
    color: [0.95, 0.93, 0.88]
    texture: {pattern: posters, seed: 12, pixels: [1024, 691], origin: [-0.5, -1.1, 2.7], u: [1, 0, 0], v: [0, 0, -1], size_m: [4, 2.7]}
  - name: floor
    reflectivity: 0.3
    color: [0.8, 0.8, 0.82]
    texture: {pattern: tiles, seed: 13, pixels: [768, 768], origin: [-0.5, -1.1, 0], u: [1, 0, 0], v: [0, 1, 0], size_m: [2.4, 2.4]}
  - name: ceiling
    reflectivity: 0.8
    color: [0.95, 0.95, 0.95]
    texture: {pattern: plaster, seed: 14, pixels: [600, 440], origin: [-0.5, -1.1, 2.7], u: [1, 0, 0], v: [0, 1, 0], size_m: [3, 2.2]}
  - {name: door, reflectivity: 0.25, color: [0.55, 0.36, 0.2]}
  - {name: metal, reflectivity: 0.4, color: [0.5, 0.55, 0.6]}
  - {name: extinguisher_red, reflectivity: 0.35, color: [0.8, 0.1, 0.08]}
objects:
  # floor and ceiling
  - type: polygon
    name: floor
    material: floor
    vertices: [[-0.5, -1.1, 0], [12, -1.1, 0], [12, 1.1, 0], [-0.5, 1.1, 0]]
  - type: polygon
    name: ceiling
    material: ceiling
    vertices: [[-0.5, -1.1, 2.7], [-0.5, 1.1, 2.7], [12, 1.1, 2.7], [12, -1.1, 2.7]]
  # left wall (y = 1.1): coplanar pieces between and above the doors share one plane
  - type: polygon
    name: left_wall_0
    material: wall_left
    vertices: [[-0.5, 1.1, 0], [-0.5, 1.1, 2.7], [2.5, 1.1, 2.7], [2.5, 1.1, 0]]
  - type: polygon
    name: left_wall_1
    material: wall_left
    vertices: [[3.4, 1.1, 0], [3.4, 1.1, 2.7], [8, 1.1, 2.7], [8, 1.1, 0]]
  - type: polygon
    name: left_wall_2
    material: wall_left
    vertices: [[8.9, 1.1, 0], [8.9, 1.1, 2.7], [12, 1.1, 2.7], [12, 1.1, 0]]
  - type: polygon
    name: left_wall_3
    material: wall_left
    vertices: [[2.5, 1.1, 2.1], [2.5, 1.1, 2.7], [3.4, 1.1, 2.7], [3.4, 1.1, 2.1]]
  - type: polygon
    name: left_wall_4
    material: wall_left
    vertices: [[8, 1.1, 2.1], [8, 1.1, 2.7], [8.9, 1.1, 2.7], [8.9, 1.1, 2.1]]
  # right wall (y = -1.1): one concave polygon around its door
  - type: polygon
    name: right_wall
    material: wall_right
    vertices: [[-0.5, -1.1, 0], [6, -1.1, 0], [6, -1.1, 2.1], [6.9, -1.1, 2.1], [6.9, -1.1, 0], [12, -1.1, 0], [12, -1.1, 2.7], [-0.5, -1.1, 2.7]]
  # end walls
  - type: polygon
    name: far_wall
    material: wall
    vertices: [[12, -1.1, 0], [12, -1.1, 2.7], [12, 1.1, 2.7], [12, 1.1, 0]]
  - type: polygon
    name: back_wall
    material: wall
    vertices: [[-0.5, -1.1, 0], [-0.5, 1.1, 0], [-0.5, 1.1, 2.7], [-0.5, -1.1, 2.7]]
  # door recess door_l1: jambs, lintel, panel, recess floor
  - type: polygon
    name: door_l1_jamb_a
    material: wall
    vertices: [[2.5, 1.1, 0], [2.5, 1.3, 0], [2.5, 1.3, 2.1], [2.5, 1.1, 2.1]]
  - type: polygon
    name: door_l1_jamb_b
    material: wall
    vertices: [[3.4, 1.1, 0], [3.4, 1.1, 2.1], [3.4, 1.3, 2.1], [3.4, 1.3, 0]]
  - type: polygon
    name: door_l1_lintel
    material: wall
    vertices: [[2.5, 1.1, 2.1], [2.5, 1.3, 2.1], [3.4, 1.3, 2.1], [3.4, 1.1, 2.1]]
  - type: polygon
    name: door_l1_panel
    material: door
    vertices: [[2.5, 1.3, 0], [3.4, 1.3, 0], [3.4, 1.3, 2.1], [2.5, 1.3, 2.1]]
  - type: polygon
    name: door_l1_floor
    material: floor
    vertices: [[2.5, 1.1, 0], [3.4, 1.1, 0], [3.4, 1.3, 0], [2.5, 1.3, 0]]
  # door recess door_l2: jambs, lintel, panel, recess floor
  - type: polygon
    name: door_l2_jamb_a
    material: wall
    vertices: [[8, 1.1, 0], [8, 1.3, 0], [8, 1.3, 2.1], [8, 1.1, 2.1]]
  - type: polygon
    name: door_l2_jamb_b
    material: wall
    vertices: [[8.9, 1.1, 0], [8.9, 1.1, 2.1], [8.9, 1.3, 2.1], [8.9, 1.3, 0]]
  - type: polygon
    name: door_l2_lintel
    material: wall
    vertices: [[8, 1.1, 2.1], [8, 1.3, 2.1], [8.9, 1.3, 2.1], [8.9, 1.1, 2.1]]
  - type: polygon
    name: door_l2_panel
    material: door
    vertices: [[8, 1.3, 0], [8.9, 1.3, 0], [8.9, 1.3, 2.1], [8, 1.3, 2.1]]
  - type: polygon
    name: door_l2_floor
    material: floor
    vertices: [[8, 1.1, 0], [8.9, 1.1, 0], [8.9, 1.3, 0], [8, 1.3, 0]]
  # door recess door_r1: jambs, lintel, panel, recess floor
  - type: polygon
    name: door_r1_jamb_a
    material: wall
    vertices: [[6, -1.1, 0], [6, -1.3, 0], [6, -1.3, 2.1], [6, -1.1, 2.1]]
  - type: polygon
    name: door_r1_jamb_b
    material: wall
    vertices: [[6.9, -1.1, 0], [6.9, -1.1, 2.1], [6.9, -1.3, 2.1], [6.9, -1.3, 0]]
  - type: polygon
    name: door_r1_lintel
    material: wall
    vertices: [[6, -1.1, 2.1], [6, -1.3, 2.1], [6.9, -1.3, 2.1], [6.9, -1.1, 2.1]]
  - type: polygon
    name: door_r1_panel
    material: door
    vertices: [[6, -1.3, 0], [6.9, -1.3, 0], [6.9, -1.3, 2.1], [6, -1.3, 2.1]]
  - type: polygon
    name: door_r1_floor
    material: floor
    vertices: [[6, -1.1, 0], [6.9, -1.1, 0], [6.9, -1.3, 0], [6, -1.3, 0]]
  # a cabinet against the right wall
  - type: box
    name: cabinet
    material: metal
    center: [10, -0.85, 0.5]
    size: [1.0, 0.5, 1.0]
  # the fire extinguisher of the paper's figure 8 (free-form: no planes)
  - type: cylinder
    name: extinguisher_body
    material: extinguisher_red
    base: [5.5, 0.99, 0.6]
    axis: [0, 0, 1]
    radius: 0.09
    height: 0.5
  - type: sphere
    name: extinguisher_top
    material: extinguisher_red
    center: [5.5, 0.99, 1.1]
    radius: 0.07
stations:
  - {name: s0, position: [0.5, 0, 0], yaw_deg: 0}
  - {name: s1, position: [4.5, 0, 0], yaw_deg: 0}
