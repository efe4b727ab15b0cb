# Goal wordings written for generalisation, before any tuning of the resolver against them
# (2026-12-18, issue 24): none is a lexicon term or in goal_wordings.yaml (a test checks).
# Kinds are the failure kinds people type every day: hyponym (a specific sort of the
# category), brand, slang, compound (a generic head word whose modifier decides), of_phrase
# ("<object> of <contents>", "<object> with ..."), child (children's words), regional.
# negatives name no simulator category. split: within each kind, in file order, the first
# wording is development, the second held_out, and so on. Rules, lexicon entries and
# thresholds may be fitted on the development half only; the held-out half is measured,
# never read while tuning (benchmarks/bench_goal_wordings.py reports both).
version: 1
wordings:
  book:
    - {text: cookbook, kind: hyponym, split: development}
    - {text: encyclopedia, kind: hyponym, split: held_out}
    - {text: dictionary, kind: hyponym, split: development}
    - {text: atlas, kind: hyponym, split: held_out}
    - {text: textbook, kind: hyponym, split: development}
    - {text: comic book, kind: hyponym, split: held_out}
    - {text: stack of books, kind: of_phrase, split: held_out}
  potted plant:
    - {text: fern, kind: hyponym, split: development}
    - {text: cactus, kind: hyponym, split: held_out}
    - {text: succulent, kind: hyponym, split: development}
    - {text: bonsai, kind: hyponym, split: held_out}
    - {text: orchid, kind: hyponym, split: development}
    - {text: ficus, kind: hyponym, split: held_out}
    - {text: monstera, kind: hyponym, split: development}
    - {text: pot of herbs, kind: of_phrase, split: development}
  sofa:
    - {text: chesterfield, kind: hyponym, split: held_out}
    - {text: divan, kind: hyponym, split: development}
    - {text: ikea sofa, kind: brand, split: development}
    - {text: davenport, kind: slang, split: development}
    - {text: comfy seat, kind: child, split: development}
    - {text: chesterfield couch, kind: regional, split: development}
  armchair:
    - {text: wingback chair, kind: hyponym, split: held_out}
  chair:
    - {text: rocking chair, kind: hyponym, split: development}
    - {text: folding chair, kind: hyponym, split: held_out}
  cup:
    - {text: espresso cup, kind: hyponym, split: development}
    - {text: tumbler, kind: hyponym, split: held_out}
    - {text: cup of tea, kind: of_phrase, split: development}
    - {text: mug of coffee, kind: of_phrase, split: held_out}
    - {text: glass of water, kind: of_phrase, split: held_out}
    - {text: sippy cup, kind: child, split: development}
  pillow:
    - {text: bolster, kind: hyponym, split: development}
    - {text: pilly, kind: child, split: held_out}
  bed:
    - {text: "four-poster", kind: hyponym, split: held_out}
    - {text: crib, kind: hyponym, split: development}
    - {text: sack, kind: slang, split: held_out}
    - {text: bed with a blue blanket, kind: of_phrase, split: development}
    - {text: beddy, kind: child, split: held_out}
  lamp:
    - {text: lava lamp, kind: hyponym, split: held_out}
  kettle:
    - {text: whistling kettle, kind: hyponym, split: development}
    - {text: russell hobbs, kind: brand, split: held_out}
  vase:
    - {text: amphora, kind: hyponym, split: held_out}
    - {text: vase of flowers, kind: of_phrase, split: development}
    - {text: vase with roses, kind: of_phrase, split: held_out}
  bench:
    - {text: pew, kind: hyponym, split: development}
  desk:
    - {text: writing bureau, kind: hyponym, split: held_out}
    - {text: computer table, kind: compound, split: held_out}
    - {text: study table, kind: compound, split: development}
  bathtub:
    - {text: clawfoot tub, kind: hyponym, split: development}
    - {text: jacuzzi, kind: brand, split: held_out}
  monitor:
    - {text: computer display, kind: hyponym, split: held_out}
    - {text: dell monitor, kind: brand, split: held_out}
  trash can:
    - {text: recycling bin, kind: hyponym, split: development}
    - {text: wheelie bin, kind: brand, split: development}
    - {text: kitchen bin, kind: compound, split: development}
    - {text: bin full of rubbish, kind: of_phrase, split: development}
    - {text: garbage pail, kind: regional, split: held_out}
  towel:
    - {text: beach towel, kind: hyponym, split: held_out}
    - {text: turkish towel, kind: brand, split: held_out}
    - {text: pile of towels, kind: of_phrase, split: held_out}
    - {text: flannel, kind: regional, split: held_out}
  laptop:
    - {text: macbook, kind: brand, split: development}
    - {text: chromebook, kind: brand, split: held_out}
    - {text: thinkpad, kind: brand, split: development}
    - {text: lappy, kind: slang, split: development}
  fridge:
    - {text: frigidaire, kind: brand, split: development}
    - {text: smeg, kind: brand, split: held_out}
    - {text: cold box, kind: slang, split: development}
  tv:
    - {text: bravia, kind: brand, split: development}
    - {text: boob tube, kind: slang, split: development}
    - {text: idiot box, kind: slang, split: held_out}
    - {text: screen on the wall, kind: of_phrase, split: held_out}
    - {text: cartoon box, kind: child, split: held_out}
    - {text: tube, kind: regional, split: development}
  toilet:
    - {text: bog, kind: slang, split: development}
    - {text: throne, kind: slang, split: held_out}
    - {text: porcelain throne, kind: slang, split: development}
    - {text: potty, kind: child, split: development}
  remote control:
    - {text: zapper, kind: slang, split: held_out}
    - {text: channel changer, kind: slang, split: development}
    - {text: doofer, kind: slang, split: held_out}
  microwave:
    - {text: nuker, kind: slang, split: held_out}
  nightstand:
    - {text: bedside stand, kind: compound, split: development}
  cabinet:
    - {text: bathroom cabinet, kind: compound, split: held_out}
    - {text: medicine cabinet, kind: compound, split: development}
    - {text: filing cabinet, kind: compound, split: held_out}
    - {text: press, kind: regional, split: development}
  bookshelf:
    - {text: wall shelf for books, kind: compound, split: development}
    - {text: shelf of books, kind: of_phrase, split: development}
  coffee table:
    - {text: lounge table, kind: compound, split: held_out}
  oven:
    - {text: kitchen stove, kind: compound, split: held_out}
    - {text: range, kind: regional, split: development}
  sink:
    - {text: kitchen basin, kind: compound, split: development}
  wardrobe:
    - {text: clothes cupboard, kind: compound, split: held_out}
    - {text: linen cupboard, kind: compound, split: development}
    - {text: almirah, kind: regional, split: held_out}
negatives:
  - {text: fireplace, split: development}
  - {text: treadmill, split: held_out}
  - {text: aquarium, split: development}
  - {text: printer, split: held_out}
  - {text: ceiling fan, split: development}
  - {text: toaster, split: held_out}
  - {text: ironing board, split: development}
  - {text: coat rack, split: held_out}
  - {text: radiator, split: development}
