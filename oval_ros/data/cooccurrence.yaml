# Object co-occurrence groups for OVAL's semantic frontier term o_s (paper Sec. III-A).
#
# P(G, S) = |groups containing G and S| / |groups containing G|; 0 if no group contains G.
# A label L "contains" member M when M, or an alias of M, occurs in L as whole words
# (case-insensitive, an optional plural "s"/"es" allowed): "grey sofa" -> sofa,
# "couch" -> sofa via the alias table, but "cup" does not match "cupboard".
# Extend freely: add members to a group, new groups, or aliases (alias: canonical member).
groups:
  bathroom: [toilet, sink, shower, towel, bathtub, mirror, toothbrush, soap, bath mat,
             toilet paper, hair dryer, laundry basket]
  kitchen: [fridge, oven, microwave, sink, kettle, cup, mug, cabinet, stove, toaster,
            dishwasher, bowl, plate, bottle, knife, pan, pot, coffee machine, kitchen counter]
  bedroom: [bed, nightstand, lamp, wardrobe, pillow, book, blanket, dresser, alarm clock,
            mirror, closet, teddy bear]
  living room: [sofa, tv, coffee table, remote control, armchair, potted plant, bookshelf,
                cushion, rug, lamp, fireplace, book, vase, speaker]
  office: [desk, chair, monitor, laptop, bookshelf, book, cup, keyboard, mouse, printer,
           office chair, filing cabinet, lamp, computer]
  dining: [dining table, chair, vase, cup, plate, bowl, bottle, wine glass, fork, spoon,
           candle, potted plant]
  corridor: [shoe rack, coat rack, umbrella, door mat, shoe, picture frame, potted plant]
aliases:
  couch: sofa
  settee: sofa
  television: tv
  tv monitor: tv
  refrigerator: fridge
  commode: toilet
  washbasin: sink
  wash basin: sink
  basin: sink
  bath: bathtub
  tub: bathtub
  cupboard: cabinet
  microwave oven: microwave
  night stand: nightstand
  bedside table: nightstand
  closet: wardrobe
  plant: potted plant
  houseplant: potted plant
  bookcase: bookshelf
  book shelf: bookshelf
  remote: remote control
  computer monitor: monitor
  notebook computer: laptop
  dining chair: chair
  stool: chair
  mug: cup
  teacup: cup
  table lamp: lamp
  floor lamp: lamp
  kitchen table: dining table
