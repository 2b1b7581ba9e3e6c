# An office room, a second indoor scene unlike the corridor: a 6 x 4.5 m
# room, 2.8 m high, with a door recess, a deep window recess, a desk, a
# cabinet, a pillar and free-form clutter (a rounded bin, a lamp globe). x east, y
# north, z up, floor at z = 0. Used by the tests as the scene of clouds from
# other sensors (a depth camera, a terrestrial laser scanner).
envrecon_scene: 1
name: office_room
description: office room with a door, a window recess, furniture and clutter
materials:
  - {name: wall, reflectivity: 0.6, color: [0.9, 0.88, 0.82]}
  - {name: floor, reflectivity: 0.3, color: [0.4, 0.38, 0.35]}
  - {name: ceiling, reflectivity: 0.8, color: [0.95, 0.95, 0.95]}
  - {name: wood, reflectivity: 0.35, color: [0.6, 0.45, 0.3]}
  - {name: glass, reflectivity: 0.1, color: [0.6, 0.7, 0.75]}
  - {name: plastic, reflectivity: 0.4, color: [0.2, 0.3, 0.6]}
objects:
  - type: polygon
    name: floor
    material: floor
    vertices: [[0, 0, 0], [6, 0, 0], [6, 4.5, 0], [0, 4.5, 0]]
  - type: polygon
    name: ceiling
    material: ceiling
    vertices: [[0, 0, 2.8], [0, 4.5, 2.8], [6, 4.5, 2.8], [6, 0, 2.8]]
  # south wall (y = 0) around a door, and the door recess
  - type: polygon
    name: south_wall
    material: wall
    vertices: [[0, 0, 0], [0, 0, 2.8], [6, 0, 2.8], [6, 0, 0], [1.9, 0, 0], [1.9, 0, 2.1], [1, 0, 2.1], [1, 0, 0]]
  - {type: polygon, name: door_jamb_a, material: wall, vertices: [[1, 0, 0], [1, 0, 2.1], [1, -0.2, 2.1], [1, -0.2, 0]]}
  - {type: polygon, name: door_jamb_b, material: wall, vertices: [[1.9, 0, 0], [1.9, -0.2, 0], [1.9, -0.2, 2.1], [1.9, 0, 2.1]]}
  - {type: polygon, name: door_lintel, material: wall, vertices: [[1, 0, 2.1], [1.9, 0, 2.1], [1.9, -0.2, 2.1], [1, -0.2, 2.1]]}
  - {type: polygon, name: door_panel, material: wood, vertices: [[1, -0.2, 0], [1, -0.2, 2.1], [1.9, -0.2, 2.1], [1.9, -0.2, 0]]}
  # north wall (y = 4.5) in four pieces around a window recess 0.25 m deep
  - {type: polygon, name: north_wall_w, material: wall, vertices: [[0, 4.5, 0], [2, 4.5, 0], [2, 4.5, 2.8], [0, 4.5, 2.8]]}
  - {type: polygon, name: north_wall_e, material: wall, vertices: [[4, 4.5, 0], [6, 4.5, 0], [6, 4.5, 2.8], [4, 4.5, 2.8]]}
  - {type: polygon, name: north_wall_below, material: wall, vertices: [[2, 4.5, 0], [4, 4.5, 0], [4, 4.5, 0.9], [2, 4.5, 0.9]]}
  - {type: polygon, name: north_wall_above, material: wall, vertices: [[2, 4.5, 2.1], [4, 4.5, 2.1], [4, 4.5, 2.8], [2, 4.5, 2.8]]}
  - {type: polygon, name: window_sill, material: wall, vertices: [[2, 4.5, 0.9], [2, 4.75, 0.9], [4, 4.75, 0.9], [4, 4.5, 0.9]]}
  - {type: polygon, name: window_head, material: wall, vertices: [[2, 4.5, 2.1], [4, 4.5, 2.1], [4, 4.75, 2.1], [2, 4.75, 2.1]]}
  - {type: polygon, name: window_reveal_w, material: wall, vertices: [[2, 4.5, 0.9], [2, 4.5, 2.1], [2, 4.75, 2.1], [2, 4.75, 0.9]]}
  - {type: polygon, name: window_reveal_e, material: wall, vertices: [[4, 4.5, 0.9], [4, 4.75, 0.9], [4, 4.75, 2.1], [4, 4.5, 2.1]]}
  - {type: polygon, name: window_glass, material: glass, vertices: [[2, 4.75, 0.9], [4, 4.75, 0.9], [4, 4.75, 2.1], [2, 4.75, 2.1]]}
  - {type: polygon, name: west_wall, material: wall, vertices: [[0, 0, 0], [0, 4.5, 0], [0, 4.5, 2.8], [0, 0, 2.8]]}
  - {type: polygon, name: east_wall, material: wall, vertices: [[6, 0, 0], [6, 0, 2.8], [6, 4.5, 2.8], [6, 4.5, 0]]}
  # furniture
  - {type: box, name: desk, material: wood, center: [4.2, 1.2, 0.375], size: [1.6, 0.8, 0.75]}
  - {type: box, name: cabinet, material: wood, center: [0.3, 3.4, 1.0], size: [0.6, 1.2, 2.0]}
  - {type: box, name: pillar, material: wall, center: [5.8, 2.4, 1.4], size: [0.4, 0.5, 2.8]}
  # free-form clutter: no planes
  - {type: capsule, name: bin, material: plastic, p0: [2.6, 0.8, 0.16], p1: [2.6, 0.8, 0.5], radius: 0.16}
  - {type: sphere, name: lamp_globe, material: plastic, center: [1.6, 3.2, 1.3], radius: 0.2}
stations:
  - {name: s0, position: [2.0, 2.0, 0], yaw_deg: 0}
  - {name: s1, position: [4.2, 3.0, 0], yaw_deg: 180}
