# Typical size s of household objects for the searched-area model
# (oval_ros/navigation/searched.py): the square root of the object's front-view area in
# metres (width x height as a camera at standing height sees it), rounded. Keys are the
# lexicon's concepts (their first term in lexicon.yaml); a concept missing here is searched
# for with SearchedConfig.default_size. Real-world typical sizes, not any world's.
sizes:
  toilet: 0.55
  sink: 0.45
  shower: 1.2
  towel: 0.4
  bathtub: 0.9
  mirror: 0.6
  fridge: 1.1
  oven: 0.6
  microwave: 0.4
  kettle: 0.2
  cup: 0.09
  cabinet: 0.8
  bed: 1.0
  nightstand: 0.5
  lamp: 0.35
  wardrobe: 1.4
  pillow: 0.4
  sofa: 1.1
  tv: 0.7
  coffee table: 0.55
  remote control: 0.08
  armchair: 0.85
  potted plant: 0.5
  bookshelf: 1.2
  book: 0.2
  desk: 0.9
  chair: 0.65
  monitor: 0.4
  laptop: 0.3
  dining table: 1.0
  vase: 0.25
  trash can: 0.35
  bench: 0.7
