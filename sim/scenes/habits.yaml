# How this household keeps its home: for each COCO class, where its objects are put, as a distribution
# over region ids of world.yaml. Rules are tried in order; the first whose `when` matches the time wins
# (`days`: mon..sun or weekday/weekend; `hours`: [from, to) local hours). A rule without `when` is the default.
# Deliberately local: several rules contradict commonsense (bottles in the fridge and on the dining table,
# the remote on the TV stand, the teddy bear on the sofa, the hair drier and toothbrush by the front door).
# The learner never reads this file; evaluation does (`tidykb sim truth`).
residents:
  # Between two patrols each object is picked up and put back by the habits with this probability...
  move_probability: 0.22
  # ...and with this one when it is not where the habit for the coming time wants it.
  off_habit_move_probability: 0.7
  # A move puts the object somewhere unusual (ground truth marks it) with this probability.
  unusual_probability: 0.035
classes:
  bottle:
    - when: {hours: [19, 24]}
      regions: {dining_table_top: 0.6, fridge_shelf_2: 0.4}
    - regions: {fridge_shelf_2: 0.45, fridge_shelf_1: 0.2, dining_table_top: 0.35}
  cup:
    - when: {hours: [6, 11]}
      regions: {dining_table_top: 0.6, counter_top: 0.2, cupboard_shelf_2: 0.2}
    - regions: {cupboard_shelf_2: 0.5, counter_top: 0.3, desk_top: 0.2}
  wine glass:
    - when: {days: [fri, sat], hours: [19, 24]}
      regions: {coffee_table_top: 0.7, cupboard_shelf_3: 0.3}
    - regions: {cupboard_shelf_3: 0.8, counter_top: 0.2}
  fork:
    - when: {hours: [11, 15]}
      regions: {dining_table_top: 0.5, sink_basin: 0.3, counter_top: 0.2}
    - regions: {counter_top: 0.7, sink_basin: 0.3}
  knife:
    - when: {hours: [11, 15]}
      regions: {dining_table_top: 0.5, sink_basin: 0.3, counter_top: 0.2}
    - regions: {counter_top: 0.75, sink_basin: 0.25}
  spoon:
    - when: {hours: [6, 11]}
      regions: {dining_table_top: 0.5, sink_basin: 0.3, counter_top: 0.2}
    - regions: {counter_top: 0.6, sink_basin: 0.4}
  bowl:
    - when: {hours: [6, 11]}
      regions: {dining_table_top: 0.6, sink_basin: 0.3, cupboard_shelf_1: 0.1}
    - regions: {cupboard_shelf_1: 0.6, sink_basin: 0.2, dining_table_top: 0.2}
  banana:
    - regions: {dining_table_top: 0.7, counter_top: 0.3}
  apple:
    - regions: {fridge_shelf_1: 0.5, dining_table_top: 0.5}
  orange:
    - regions: {dining_table_top: 0.6, fridge_shelf_1: 0.4}
  donut:
    - when: {days: [weekend]}
      regions: {coffee_table_top: 0.6, counter_top: 0.4}
    - regions: {counter_top: 0.5, fridge_shelf_3: 0.5}
  cake:
    - when: {days: [weekend], hours: [12, 19]}
      regions: {dining_table_top: 0.7, fridge_shelf_1: 0.3}
    - regions: {fridge_shelf_1: 1.0}
  potted plant:
    - regions: {desk_top: 0.5, entrance_shelf_top: 0.5}
  laptop:
    - when: {days: [weekday], hours: [6, 18]}
      regions: {desk_top: 0.9, dining_table_top: 0.1}
    - when: {hours: [18, 24]}
      regions: {sofa_seat: 0.5, coffee_table_top: 0.5}
    - regions: {coffee_table_top: 0.5, sofa_seat: 0.3, desk_top: 0.2}
  mouse:
    - regions: {desk_top: 0.9, coffee_table_top: 0.1}
  remote:
    - when: {hours: [19, 24]}
      regions: {tv_stand_top: 0.4, coffee_table_top: 0.4, sofa_seat: 0.2}
    - regions: {tv_stand_top: 0.85, coffee_table_top: 0.15}
  keyboard:
    - regions: {desk_top: 0.85, tv_stand_level_1: 0.15}
  book:
    - when: {hours: [19, 24]}
      regions: {sofa_seat: 0.3, coffee_table_top: 0.3, bookshelf_level_2: 0.2, bookshelf_level_3: 0.2}
    - regions: {bookshelf_level_2: 0.3, bookshelf_level_3: 0.3, coffee_table_top: 0.2, desk_top: 0.2}
  clock:
    - regions: {bookshelf_level_4: 0.8, tv_stand_top: 0.2}
  vase:
    - regions: {dining_table_top: 0.8, entrance_shelf_top: 0.2}
  scissors:
    - regions: {desk_top: 0.5, entrance_shelf_level_2: 0.5}
  teddy bear:
    - regions: {sofa_seat: 0.85, bookshelf_level_1: 0.15}
  hair drier:
    - regions: {entrance_shelf_level_2: 0.8, cupboard_shelf_1: 0.2}
  toothbrush:
    - regions: {entrance_shelf_top: 0.7, sink_basin: 0.3}
  backpack:
    - when: {days: [weekend]}
      regions: {sofa_seat: 0.5, entrance_shelf_level_1: 0.5}
    - regions: {entrance_shelf_level_1: 0.85, sofa_seat: 0.15}
  umbrella:
    - regions: {entrance_shelf_top: 0.8, entrance_shelf_level_1: 0.2}
  handbag:
    - regions: {entrance_shelf_level_1: 0.5, dining_table_top: 0.3, sofa_seat: 0.2}
  sports ball:
    - regions: {bookshelf_level_1: 0.7, tv_stand_level_1: 0.3}
  baseball glove:
    - regions: {bookshelf_level_1: 0.5, entrance_shelf_level_2: 0.5}
