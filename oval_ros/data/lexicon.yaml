# Curated household synonym lexicon: the first layer of goal-synonym expansion.
#
# Format: a mapping "canonical term: [synonym, ...]". A goal that equals (after label
# normalisation) the canonical term or any synonym of a group gets every other term of that
# group. A term belongs to one group only (the loader refuses duplicates), so ambiguous
# words are placed with care or left out:
# - "monitor" is its own group (a computer screen), not a synonym of tv;
# - "table" alone is left out: it would mean coffee, dining, side or desk;
# - "cupboard" is a cabinet; "closet" a wardrobe; "couch" a sofa;
# - "screen", "display", "bin", "range" and "notebook" alone are left out: each names
#   more than one household thing.
toilet: [toilet bowl, commode, wc, water closet, lavatory]
sink: [washbasin, wash basin, basin, washbowl, kitchen sink, bathroom sink]
shower: [shower stall, shower cubicle, shower enclosure, shower head]
towel: [bath towel, hand towel, towel rack, towel rail]
bathtub: [bath tub, tub, bath]
mirror: [wall mirror, looking glass, vanity mirror]
fridge: [refrigerator, icebox, fridge freezer, refrigerator freezer]
oven: [stove, cooker, cooktop, stovetop, kitchen range]
microwave: [microwave oven]
kettle: [electric kettle, teakettle, tea kettle]
cup: [mug, coffee cup, teacup, tea cup, coffee mug]
cabinet: [cupboard, kitchen cabinet, storage cabinet, sideboard, dresser, chest of drawers]
bed: [double bed, single bed, bunk bed, mattress, bedframe, bed frame]
nightstand: [night stand, bedside table, night table, bedside cabinet]
lamp: [table lamp, floor lamp, desk lamp, reading lamp, lampshade]
wardrobe: [closet, armoire, clothes closet, wardrobe closet]
pillow: [cushion, throw pillow, bed pillow]
sofa: [couch, settee, sectional, loveseat, love seat, sofa bed]
tv: [television, television set, tv set, flat screen tv, flat screen television,
     smart tv]
coffee table: [cocktail table, center table, centre table]
remote control: [remote, tv remote, remote controller, clicker]
armchair: [arm chair, easy chair, recliner, lounge chair, club chair]
potted plant: [houseplant, house plant, plant pot, pot plant, indoor plant, flower pot,
               flowerpot, plant]
bookshelf: [bookcase, book shelf, shelving unit, book case]
book: [books, hardcover, paperback, novel]
desk: [writing desk, computer desk, office desk, work desk, study desk]
chair: [dining chair, office chair, desk chair, kitchen chair]
monitor: [computer monitor, computer screen, lcd monitor]
laptop: [notebook computer, laptop computer]
dining table: [dinner table, kitchen table, dining room table]
vase: [flower vase]
trash can: [trash bin, garbage can, garbage bin, waste bin, wastebasket, waste basket,
            rubbish bin, dustbin]
bench: [bench seat, storage bench, piano bench]
