# The home: furniture instances (classes are tidy: ontology local names), the regions where objects rest,
# doors and object instances. Region boxes: `center` (map frame, m), `yaw` (rad), `half_extents` (m, in the
# region's own frame); relation `on_top` = the volume just above a support surface, `inside` = an enclosed level.
# An object rests in a region when its centre lies in the box. `local_center` is the centre in the furniture
# frame (x width, y depth with the front at -depth/2, z up); tests check these boxes against sim/furniture.py.
# `approach`: a base pose [x, y, yaw] in front of the piece from which the arm reaches its regions.
name: home
description: A kitchen + dining + living apartment, 8 x 6 m (x 0..8, y 0..6; kitchen along the north wall y=6, living room east).
frame: 'map: x east, y north, z up, metres; yaw in radians about z'
room:
  size: [8.0, 6.0]
  wall_height: 2.4
  wall_thickness: 0.1
  doorway: {wall: west, from: 1.0, to: 2.0}
  wall_rgba: [0.93, 0.91, 0.86, 1]
  floor_rgba: [0.62, 0.46, 0.32, 1]
robot:
  dock: [4.5, 2.4, 1.5708]
furniture:
- id: cupboard
  class: Cupboard
  template: cabinet
  pose: [0.5, 5.7, 0.0]
  size: [0.9, 0.5, 1.9]
  params:
    rgba: [0.78, 0.62, 0.42, 1]
    inner_rgba: [0.88, 0.78, 0.62, 1]
    levels: [0.12, 0.72, 1.3]
    region_kind: CupboardInside
    region_prefix: shelf
  approach: [0.5, 5.05, 1.5708]
  regions:
  - id: cupboard_shelf_1
    kind: CupboardInside
    relation: inside
    local_center: [0.0, -0.01, 0.41]
    center: [0.5, 5.69, 0.41]
    yaw: 0.0
    half_extents: [0.415, 0.225, 0.29]
  - id: cupboard_shelf_2
    kind: CupboardInside
    relation: inside
    local_center: [0.0, -0.01, 1.0]
    center: [0.5, 5.69, 1.0]
    yaw: 0.0
    half_extents: [0.415, 0.225, 0.28]
  - id: cupboard_shelf_3
    kind: CupboardInside
    relation: inside
    local_center: [0.0, -0.01, 1.59]
    center: [0.5, 5.69, 1.59]
    yaw: 0.0
    half_extents: [0.415, 0.225, 0.29]
  door:
    id: cupboard_door
    joint: cupboard_door_hinge
    hinge_side: right
    hinge_local: [0.45, -0.253, 0.0]
    hinge_pos: [0.95, 5.447, 0.0]
    axis: [0.0, 0.0, 1.0]
    range: [0.0, 2.0]
    thickness: 0.025
    rgba: [0.72, 0.56, 0.38, 1]
    handle: cupboard_door_handle
- id: fridge
  class: Refrigerator
  template: cabinet
  pose: [1.35, 5.6, 0.0]
  size: [0.7, 0.7, 1.8]
  params:
    rgba: [0.93, 0.94, 0.96, 1]
    inner_rgba: [0.85, 0.92, 0.97, 1]
    levels: [0.45, 0.9, 1.35]
    wall: 0.04
    region_kind: FridgeShelf
    region_prefix: shelf
  approach: [1.35, 4.85, 1.5708]
  regions:
  - id: fridge_shelf_1
    kind: FridgeShelf
    relation: inside
    local_center: [0.0, -0.02, 0.655]
    center: [1.35, 5.58, 0.655]
    yaw: 0.0
    half_extents: [0.295, 0.315, 0.205]
  - id: fridge_shelf_2
    kind: FridgeShelf
    relation: inside
    local_center: [0.0, -0.02, 1.105]
    center: [1.35, 5.58, 1.105]
    yaw: 0.0
    half_extents: [0.295, 0.315, 0.205]
  - id: fridge_shelf_3
    kind: FridgeShelf
    relation: inside
    local_center: [0.0, -0.02, 1.555]
    center: [1.35, 5.58, 1.555]
    yaw: 0.0
    half_extents: [0.295, 0.315, 0.205]
  door:
    id: fridge_door
    joint: fridge_door_hinge
    hinge_side: right
    hinge_local: [0.35, -0.353, 0.0]
    hinge_pos: [1.7, 5.247, 0.0]
    axis: [0.0, 0.0, 1.0]
    range: [0.0, 2.0]
    thickness: 0.04
    rgba: [0.9, 0.91, 0.93, 1]
    handle: fridge_door_handle
- id: counter
  class: Counter
  template: counter
  pose: [2.45, 5.7, 0.0]
  size: [1.4, 0.6, 0.9]
  params:
    rgba: [0.55, 0.38, 0.25, 1]
    top_rgba: [0.28, 0.28, 0.3, 1]
  approach: [2.45, 5.0, 1.5708]
  regions:
  - id: counter_top
    kind: CounterTop
    relation: on_top
    local_center: [0.0, 0.0, 1.1]
    center: [2.45, 5.7, 1.1]
    yaw: 0.0
    half_extents: [0.665, 0.265, 0.2]
- id: sink
  class: Sink
  template: sink
  pose: [3.55, 5.7, 0.0]
  size: [0.8, 0.6, 0.9]
  params:
    rgba: [0.55, 0.38, 0.25, 1]
    top_rgba: [0.28, 0.28, 0.3, 1]
  approach: [3.55, 5.0, 1.5708]
  regions:
  - id: sink_basin
    kind: SinkBasin
    relation: inside
    local_center: [0.0, 0.0, 0.85]
    center: [3.55, 5.7, 0.85]
    yaw: 0.0
    half_extents: [0.235, 0.175, 0.15]
- id: bin
  class: Bin
  template: bin
  pose: [4.3, 5.8, 0.0]
  size: [0.35, 0.35, 0.5]
  params:
    rgba: [0.4, 0.42, 0.45, 1]
  approach: [4.3, 5.225, 1.5708]
  regions:
  - id: bin_inside
    kind: BinInside
    relation: inside
    local_center: [0.0, 0.0, 0.26]
    center: [4.3, 5.8, 0.26]
    yaw: 0.0
    half_extents: [0.145, 0.145, 0.24]
- id: entrance_shelf
  class: EntranceShelf
  template: cabinet
  pose: [0.2, 2.6, 1.5708]
  size: [0.9, 0.4, 0.9]
  params:
    rgba: [0.7, 0.55, 0.4, 1]
    levels: [0.1, 0.5]
    region_kind: ShelfLevel
    region_prefix: level
    top_region: ShelfTop
  approach: [0.8, 2.6, 3.1416]
  regions:
  - id: entrance_shelf_level_1
    kind: ShelfLevel
    relation: inside
    local_center: [0.0, -0.01, 0.29]
    center: [0.21, 2.6, 0.29]
    yaw: 1.5708
    half_extents: [0.415, 0.175, 0.19]
  - id: entrance_shelf_level_2
    kind: ShelfLevel
    relation: inside
    local_center: [0.0, -0.01, 0.69]
    center: [0.21, 2.6, 0.69]
    yaw: 1.5708
    half_extents: [0.415, 0.175, 0.19]
  - id: entrance_shelf_top
    kind: ShelfTop
    relation: on_top
    local_center: [0.0, 0.0, 1.1]
    center: [0.2, 2.6, 1.1]
    yaw: 1.5708
    half_extents: [0.415, 0.165, 0.2]
- id: dining_table
  class: DiningTable
  template: table
  pose: [2.4, 3.3, 0.0]
  size: [1.4, 0.9, 0.75]
  params:
    rgba: [0.6, 0.4, 0.24, 1]
  approach: [2.4, 2.45, 1.5708]
  regions:
  - id: dining_table_top
    kind: TableTop
    relation: on_top
    local_center: [0.0, 0.0, 0.95]
    center: [2.4, 3.3, 0.95]
    yaw: 0.0
    half_extents: [0.665, 0.415, 0.2]
- id: chair_1
  class: Chair
  template: chair
  pose: [1.4, 3.3, 1.5708]
  size: [0.45, 0.45, 0.9]
  params:
    rgba: [0.45, 0.3, 0.18, 1]
- id: chair_2
  class: Chair
  template: chair
  pose: [3.4, 3.3, -1.5708]
  size: [0.45, 0.45, 0.9]
  params:
    rgba: [0.45, 0.3, 0.18, 1]
- id: tv_stand
  class: TVStand
  template: cabinet
  pose: [6.2, 5.775, 0.0]
  size: [1.4, 0.45, 0.5]
  params:
    rgba: [0.15, 0.15, 0.16, 1]
    levels: [0.08]
    region_kind: ShelfLevel
    region_prefix: level
    top_region: ShelfTop
  approach: [6.2, 5.15, 1.5708]
  regions:
  - id: tv_stand_level_1
    kind: ShelfLevel
    relation: inside
    local_center: [0.0, -0.01, 0.28]
    center: [6.2, 5.765, 0.28]
    yaw: 0.0
    half_extents: [0.665, 0.2, 0.2]
  - id: tv_stand_top
    kind: ShelfTop
    relation: on_top
    local_center: [0.0, 0.0, 0.7]
    center: [6.2, 5.775, 0.7]
    yaw: 0.0
    half_extents: [0.665, 0.19, 0.2]
- id: bookshelf
  class: Bookshelf
  template: cabinet
  pose: [7.825, 4.0, -1.5708]
  size: [0.9, 0.35, 1.8]
  params:
    rgba: [0.5, 0.34, 0.2, 1]
    levels: [0.1, 0.5, 0.9, 1.3]
    region_kind: ShelfLevel
    region_prefix: level
  approach: [7.25, 4.0, 0.0]
  regions:
  - id: bookshelf_level_1
    kind: ShelfLevel
    relation: inside
    local_center: [0.0, -0.01, 0.29]
    center: [7.815, 4.0, 0.29]
    yaw: -1.5708
    half_extents: [0.415, 0.15, 0.19]
  - id: bookshelf_level_2
    kind: ShelfLevel
    relation: inside
    local_center: [0.0, -0.01, 0.69]
    center: [7.815, 4.0, 0.69]
    yaw: -1.5708
    half_extents: [0.415, 0.15, 0.19]
  - id: bookshelf_level_3
    kind: ShelfLevel
    relation: inside
    local_center: [0.0, -0.01, 1.09]
    center: [7.815, 4.0, 1.09]
    yaw: -1.5708
    half_extents: [0.415, 0.15, 0.19]
  - id: bookshelf_level_4
    kind: ShelfLevel
    relation: inside
    local_center: [0.0, -0.01, 1.54]
    center: [7.815, 4.0, 1.54]
    yaw: -1.5708
    half_extents: [0.415, 0.15, 0.24]
- id: desk
  class: Desk
  template: table
  pose: [7.7, 2.2, -1.5708]
  size: [1.2, 0.6, 0.74]
  params:
    rgba: [0.88, 0.88, 0.84, 1]
    region_kind: DeskTop
  approach: [7.0, 2.2, 0.0]
  regions:
  - id: desk_top
    kind: DeskTop
    relation: on_top
    local_center: [0.0, 0.0, 0.94]
    center: [7.7, 2.2, 0.94]
    yaw: -1.5708
    half_extents: [0.565, 0.265, 0.2]
- id: coffee_table
  class: CoffeeTable
  template: table
  pose: [6.0, 2.1, 0.0]
  size: [1.0, 0.5, 0.42]
  params:
    rgba: [0.35, 0.22, 0.14, 1]
  approach: [6.0, 1.45, 1.5708]
  regions:
  - id: coffee_table_top
    kind: TableTop
    relation: on_top
    local_center: [0.0, 0.0, 0.62]
    center: [6.0, 2.1, 0.62]
    yaw: 0.0
    half_extents: [0.465, 0.215, 0.2]
- id: sofa
  class: Sofa
  template: sofa
  pose: [6.2, 0.5, 3.1416]
  size: [2.0, 0.9, 0.85]
  params:
    rgba: [0.3, 0.4, 0.58, 1]
  approach: [6.2, 1.35, -1.5708]
  regions:
  - id: sofa_seat
    kind: SofaSeat
    relation: on_top
    local_center: [0.0, -0.1, 0.62]
    center: [6.2, 0.6, 0.62]
    yaw: 3.1416
    half_extents: [0.835, 0.335, 0.2]
decor:
- name: tv
  pose: [6.2, 5.96, 1.25]
  half: [0.55, 0.025, 0.33]
  rgba: [0.05, 0.05, 0.06, 1]
- name: tv_screen
  pose: [6.2, 5.933, 1.25]
  half: [0.52, 0.003, 0.3]
  rgba: [0.1, 0.14, 0.22, 1]
- name: rug
  pose: [6.1, 2.0, 0.003]
  half: [1.3, 0.9, 0.003]
  rgba: [0.72, 0.62, 0.48, 1]
- name: kitchen_floor
  pose: [2.35, 4.25, 0.001]
  half: [2.35, 1.75, 0.001]
  rgba: [0.8, 0.8, 0.76, 1]
- name: picture
  pose: [0.012, 4.2, 1.55]
  half: [0.01, 0.45, 0.3]
  rgba: [0.85, 0.55, 0.25, 1]
- name: picture_inner
  pose: [0.024, 4.2, 1.55]
  half: [0.004, 0.4, 0.25]
  rgba: [0.35, 0.55, 0.75, 1]
- name: window
  pose: [3.0, 5.99, 1.55]
  half: [0.55, 0.005, 0.4]
  rgba: [0.7, 0.85, 0.97, 1]
- name: floor_lamp_pole
  pose: [7.6, 0.4, 0.8]
  half: [0.015, 0.015, 0.8]
  rgba: [0.2, 0.2, 0.2, 1]
- name: floor_lamp_shade
  pose: [7.6, 0.4, 1.65]
  half: [0.18, 0.18, 0.12]
  rgba: [0.98, 0.93, 0.78, 1]
objects:
- {id: bottle_1, kind: bottle}
- {id: bottle_2, kind: bottle}
- {id: bottle_3, kind: bottle}
- {id: bottle_4, kind: bottle}
- {id: cup_1, kind: cup}
- {id: cup_2, kind: cup}
- {id: cup_3, kind: cup}
- {id: cup_4, kind: cup}
- {id: wine_glass_1, kind: wine_glass}
- {id: wine_glass_2, kind: wine_glass}
- {id: wine_glass_3, kind: wine_glass}
- {id: fork_1, kind: fork}
- {id: fork_2, kind: fork}
- {id: knife_1, kind: knife}
- {id: knife_2, kind: knife}
- {id: spoon_1, kind: spoon}
- {id: spoon_2, kind: spoon}
- {id: bowl_1, kind: bowl}
- {id: bowl_2, kind: bowl}
- {id: bowl_3, kind: bowl}
- {id: banana_1, kind: banana}
- {id: banana_2, kind: banana}
- {id: apple_1, kind: apple}
- {id: apple_2, kind: apple}
- {id: apple_3, kind: apple}
- {id: orange_1, kind: orange}
- {id: orange_2, kind: orange}
- {id: orange_3, kind: orange}
- {id: donut_1, kind: donut}
- {id: donut_2, kind: donut}
- {id: cake_1, kind: cake}
- {id: potted_plant_1, kind: potted_plant}
- {id: potted_plant_2, kind: potted_plant}
- {id: laptop_1, kind: laptop}
- {id: mouse_1, kind: mouse}
- {id: remote_1, kind: remote}
- {id: remote_2, kind: remote}
- {id: keyboard_1, kind: keyboard}
- id: book_1
  kind: book
  colour: [0.2, 0.3, 0.7, 1]
- id: book_2
  kind: book
  colour: [0.7, 0.15, 0.15, 1]
- id: book_3
  kind: book
  colour: [0.15, 0.55, 0.25, 1]
- id: book_4
  kind: book
  colour: [0.85, 0.75, 0.2, 1]
- id: book_5
  kind: book
  colour: [0.45, 0.2, 0.55, 1]
- {id: clock_1, kind: clock}
- {id: vase_1, kind: vase}
- {id: scissors_1, kind: scissors}
- {id: teddy_bear_1, kind: teddy_bear}
- {id: hair_drier_1, kind: hair_drier}
- {id: toothbrush_1, kind: toothbrush}
- {id: backpack_1, kind: backpack}
- {id: umbrella_1, kind: umbrella}
- {id: handbag_1, kind: handbag}
- {id: sports_ball_1, kind: sports_ball}
- {id: baseball_glove_1, kind: baseball_glove}
