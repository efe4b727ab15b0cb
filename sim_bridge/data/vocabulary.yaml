# Wordings the simulated open-vocabulary auto-labeller (sim_bridge/labeller.py) draws from.
#
# categories: for each of the simulator's 33 object categories, the list of labels a
#   Grounded-SAM2 / Florence-2 auto-labeller might print for it. The first entry is the
#   canonical wording; every list has >= 3 entries and at least one multi-word entry.
#   No wording is shared by two categories. Some wordings deliberately contain another
#   category's word on a word boundary where real labellers do it ("desk lamp" contains
#   "desk", "microwave oven" contains "oven", "bed pillow" contains "bed"), and some contain
#   junk words ("floor lamp", "wall mirror"), so that memory queries and keyword filters
#   meet the same traps they meet with a real labeller.
# confusions: category -> categories it is mistaken for when the labeller gets it wrong
#   (a wrong label is one wording of one of these, chosen uniformly). Every category has
#   an entry.
# junk: labels emitted for non-object regions: "wall" regions, floor-level regions in the
#   lower image half ("floor"), in the upper half ("ceiling"), and whole-scene labels.
version: 1
categories:
  toilet: [toilet, toilet bowl, wc, flush toilet]
  sink: [sink, washbasin, bathroom sink, kitchen sink, wash basin]
  shower: [shower, shower stall, shower cabin, shower enclosure]
  towel: [towel, bath towel, hand towel, folded towel]
  bathtub: [bathtub, bath tub, tub, bath]
  mirror: [mirror, wall mirror, bathroom mirror, framed mirror]
  fridge: [fridge, refrigerator, fridge freezer, kitchen refrigerator]
  oven: [oven, stove, kitchen oven, cooking range]
  microwave: [microwave, microwave oven, microwave appliance]
  kettle: [kettle, electric kettle, tea kettle]
  cup: [cup, mug, coffee cup, tea cup, coffee mug]
  cabinet: [cabinet, cupboard, kitchen cabinet, storage cabinet]
  bed: [bed, double bed, single bed, bed frame]
  nightstand: [nightstand, night stand, bedside table, bedside cabinet]
  lamp: [lamp, table lamp, desk lamp, floor lamp, light]
  wardrobe: [wardrobe, closet, armoire, clothes cabinet]
  pillow: [pillow, cushion, throw pillow, bed pillow]
  sofa: [sofa, couch, sectional couch, loveseat, sofa couch]
  tv: [tv, television, flat screen tv, tv screen]
  coffee table: [coffee table, low table, living room table, center table]
  remote control: [remote control, remote, tv remote, controller]
  armchair: [armchair, arm chair, recliner, sofa chair, lounge chair]
  potted plant: [potted plant, plant, houseplant, flower pot, indoor plant]
  bookshelf: [bookshelf, bookcase, book shelf, shelving unit, shelf]
  book: [book, books, hardcover book, novel]
  desk: [desk, writing desk, office desk, computer desk]
  chair: [chair, dining chair, office chair, wooden chair, desk chair]
  monitor: [monitor, computer monitor, computer screen, display]
  laptop: [laptop, laptop computer, notebook computer, notebook]
  dining table: [dining table, kitchen table, dinner table, table]
  vase: [vase, flower vase, ceramic vase, glass vase]
  trash can: [trash can, trash bin, garbage bin, waste basket, bin]
  bench: [bench, wooden bench, storage bench, bench seat]
confusions:
  toilet: [sink, bathtub]
  sink: [bathtub, toilet]
  shower: [bathtub, wardrobe]
  towel: [pillow, book]
  bathtub: [sink, shower]
  mirror: [tv, monitor]
  fridge: [wardrobe, cabinet]
  oven: [microwave, cabinet]
  microwave: [oven, tv]
  kettle: [vase, cup]
  cup: [vase, kettle]
  cabinet: [wardrobe, nightstand]
  bed: [sofa, bench]
  nightstand: [cabinet, desk]
  lamp: [vase, potted plant]
  wardrobe: [cabinet, fridge]
  pillow: [towel, book]
  sofa: [armchair, bed]
  tv: [monitor, mirror]
  coffee table: [dining table, desk]
  remote control: [book, laptop]
  armchair: [sofa, chair]
  potted plant: [vase, lamp]
  bookshelf: [cabinet, wardrobe]
  book: [remote control, laptop]
  desk: [dining table, coffee table]
  chair: [armchair, bench]
  monitor: [tv, laptop]
  laptop: [monitor, book]
  dining table: [desk, coffee table]
  vase: [cup, potted plant]
  trash can: [vase, cabinet]
  bench: [coffee table, sofa]
junk:
  wall: [wall]
  floor: [floor]
  ceiling: [ceiling]
  scene: [various objects, room, indoor scene]
