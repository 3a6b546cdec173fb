# Object kinds: what a thing is, apart from where it is (instances live in world.yaml).
# shape: box (size = full x, y, z in m), cylinder (size = [diameter, height]), sphere (size = [diameter]).
# Every kind rests on its largest flat face; `size` is given in that resting pose.
# coco: the MS-COCO label the detector reports (vision_msgs hypothesis.class_id).
# The 29 classes are the COCO classes with a Housekeep match in shared/data/coco80_crosswalk.csv, less toaster.
kinds:
  bottle:         {coco: bottle,         shape: cylinder, size: [0.07, 0.25],        colour: [0.20, 0.55, 0.30, 1], mass: 0.60, portable: true}
  cup:            {coco: cup,            shape: cylinder, size: [0.08, 0.10],        colour: [0.92, 0.92, 0.86, 1], mass: 0.25, portable: true}
  wine_glass:     {coco: wine glass,     shape: cylinder, size: [0.07, 0.18],        colour: [0.75, 0.85, 0.95, 1], mass: 0.15, portable: true}
  fork:           {coco: fork,           shape: box,      size: [0.19, 0.025, 0.012], colour: [0.75, 0.75, 0.78, 1], mass: 0.04, portable: true}
  knife:          {coco: knife,          shape: box,      size: [0.22, 0.022, 0.012], colour: [0.70, 0.70, 0.74, 1], mass: 0.05, portable: true}
  spoon:          {coco: spoon,          shape: box,      size: [0.17, 0.035, 0.012], colour: [0.80, 0.80, 0.82, 1], mass: 0.04, portable: true}
  bowl:           {coco: bowl,           shape: cylinder, size: [0.16, 0.07],        colour: [0.90, 0.45, 0.20, 1], mass: 0.30, portable: true}
  banana:         {coco: banana,         shape: box,      size: [0.18, 0.045, 0.04], colour: [0.95, 0.85, 0.20, 1], mass: 0.12, portable: true}
  apple:          {coco: apple,          shape: sphere,   size: [0.08],              colour: [0.80, 0.10, 0.10, 1], mass: 0.18, portable: true}
  orange:         {coco: orange,         shape: sphere,   size: [0.08],              colour: [1.00, 0.55, 0.05, 1], mass: 0.20, portable: true}
  donut:          {coco: donut,          shape: cylinder, size: [0.10, 0.035],       colour: [0.85, 0.55, 0.60, 1], mass: 0.07, portable: true}
  cake:           {coco: cake,           shape: cylinder, size: [0.22, 0.09],        colour: [0.95, 0.90, 0.75, 1], mass: 0.80, portable: true}
  potted_plant:   {coco: potted plant,   shape: cylinder, size: [0.16, 0.30],        colour: [0.20, 0.60, 0.15, 1], mass: 1.50, portable: true}
  laptop:         {coco: laptop,         shape: box,      size: [0.33, 0.23, 0.025], colour: [0.25, 0.25, 0.28, 1], mass: 1.40, portable: true}
  mouse:          {coco: mouse,          shape: box,      size: [0.11, 0.06, 0.035], colour: [0.15, 0.15, 0.15, 1], mass: 0.10, portable: true}
  remote:         {coco: remote,         shape: box,      size: [0.18, 0.05, 0.022], colour: [0.08, 0.08, 0.08, 1], mass: 0.12, portable: true}
  keyboard:       {coco: keyboard,       shape: box,      size: [0.44, 0.14, 0.03],  colour: [0.85, 0.85, 0.85, 1], mass: 0.60, portable: true}
  book:           {coco: book,           shape: box,      size: [0.23, 0.16, 0.035], colour: [0.20, 0.30, 0.70, 1], mass: 0.40, portable: true}
  clock:          {coco: clock,          shape: box,      size: [0.20, 0.06, 0.20],  colour: [0.95, 0.95, 0.95, 1], mass: 0.50, portable: true}
  vase:           {coco: vase,           shape: cylinder, size: [0.12, 0.25],        colour: [0.20, 0.35, 0.80, 1], mass: 0.70, portable: true}
  scissors:       {coco: scissors,       shape: box,      size: [0.17, 0.07, 0.012], colour: [0.85, 0.15, 0.20, 1], mass: 0.08, portable: true}
  teddy_bear:     {coco: teddy bear,     shape: box,      size: [0.22, 0.16, 0.30],  colour: [0.55, 0.35, 0.18, 1], mass: 0.40, portable: true}
  hair_drier:     {coco: hair drier,     shape: box,      size: [0.24, 0.08, 0.18],  colour: [0.85, 0.30, 0.60, 1], mass: 0.50, portable: true}
  toothbrush:     {coco: toothbrush,     shape: box,      size: [0.19, 0.02, 0.02],  colour: [0.20, 0.70, 0.90, 1], mass: 0.02, portable: true}
  backpack:       {coco: backpack,       shape: box,      size: [0.30, 0.18, 0.34],  colour: [0.15, 0.30, 0.20, 1], mass: 1.20, portable: true}
  umbrella:       {coco: umbrella,       shape: box,      size: [0.65, 0.06, 0.06],  colour: [0.10, 0.10, 0.35, 1], mass: 0.45, portable: true}
  handbag:        {coco: handbag,        shape: box,      size: [0.30, 0.12, 0.22],  colour: [0.60, 0.15, 0.15, 1], mass: 0.60, portable: true}
  sports_ball:    {coco: sports ball,    shape: sphere,   size: [0.20],              colour: [0.95, 0.95, 0.95, 1], mass: 0.40, portable: true}
  baseball_glove: {coco: baseball glove, shape: box,      size: [0.25, 0.20, 0.10],  colour: [0.60, 0.35, 0.15, 1], mass: 0.60, portable: true}
