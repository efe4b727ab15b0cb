"""Hyponyms of lexicon concepts identified through the packaged WordNet (no ROS)."""

from __future__ import annotations

from pathlib import Path

import pytest

from oval_ros.goals.hypernyms import HypernymConcepts
from oval_ros.goals.resolution import GoalResolver
from oval_ros.goals.synonyms import LexiconLayer, Sense, SynonymProvider, WordNetLayer


@pytest.fixture(scope="module")
def concepts() -> HypernymConcepts:
    return HypernymConcepts(LexiconLayer(), WordNetLayer())


def resolver(lexicon: LexiconLayer | None = None, **rule: float) -> GoalResolver:
    return GoalResolver(SynonymProvider(lexicon, [WordNetLayer()]), spelling=False,
                        **rule)  # type: ignore[arg-type]


@pytest.mark.parametrize(("word", "concept"), [
    ("chiffonier", "cabinet"),      # a chest of drawers, though its lemma "commode" is a toilet
    ("ficus", "potted plant"),      # a genus: through its members, fig trees, up to "plant"
    ("cactus", "potted plant"),
    ("hardback", "book"),
    ("divan", "sofa"),
    ("futon", "bed"),
    ("freezer", "fridge"),
    ("tallboy", "cabinet"),
    ("geranium", "potted plant"),
    ("stein", "cup"),
    ("wastebin", "trash can"),
    ("potty", "toilet"),
])
def test_hyponyms_resolve_to_their_concept(word: str, concept: str) -> None:
    found = resolver().resolve(f"the {word}")
    assert (found.goal, found.via) == (concept, "wordnet"), found.describe()
    assert found.terms == GoalResolver(spelling=False).resolve(concept).terms


def test_lexicon_terms_resolve_through_wordnet_without_them(tmp_path: Path) -> None:
    # The brief's examples are lexicon terms today; without them WordNet finds the concept.
    lexicon = tmp_path / "lexicon.yaml"
    lexicon.write_text("book: [volume]\nwardrobe: [closet]\nsofa: [couch]\n"
                       "armchair: [easy chair]\nchair: [dining chair]\n"
                       "potted plant: [houseplant, plant]\n")
    wordnet = resolver(LexiconLayer(lexicon))
    for word, concept in [("paperback", "book"), ("armoire", "wardrobe"),
                          ("loveseat", "sofa"), ("recliner", "armchair")]:
        found = wordnet.resolve(word)
        assert (found.goal, found.via) == (concept, "wordnet"), (word, found.describe())


def test_senses_that_disagree_are_reported_ambiguous(tmp_path: Path) -> None:
    # "commode": a toilet first, then a chiffonier (a chest of drawers): two concepts, in
    # sense order; both are searched for, the first sense's first.
    lexicon = tmp_path / "lexicon.yaml"
    lexicon.write_text("toilet: [toilet bowl, can]\ncabinet: [chest of drawers]\n")
    layers = resolver(LexiconLayer(lexicon))
    assert layers.hypernyms is not None
    identified = layers.hypernyms.identify("commode")
    assert identified.concept == "" and identified.competitors == ("toilet", "cabinet")
    assert identified.reason == "senses disagree: cabinet, toilet"
    found = layers.resolve("commode")
    assert (found.goal, found.via, found.competing) == ("toilet", "wordnet",
                                                        ("toilet", "cabinet"))
    assert found.ambiguous and "ambiguous between toilet and cabinet" in found.describe()
    search = layers.search("commode")
    assert search.competing == ("toilet", "cabinet")
    assert search.terms == ("toilet", "toilet bowl", "can", "cabinet", "chest of drawer")
    # With one sense considered, the first decides.
    first = resolver(LexiconLayer(lexicon), wordnet_senses=1).resolve("commode")
    assert (first.goal, first.via, first.competing) == ("toilet", "wordnet", ())
    assert not first.ambiguous


def test_a_first_sense_outside_the_household_is_not_overruled(
        concepts: HypernymConcepts) -> None:
    # "pot": a cooking pot first, a potty only later; "bureau": an agency, then a chest
    # of drawers; "lounger": an idler, then a recliner (untagged: all three senses count).
    for word in ("pot", "bureau", "lounger"):
        assert concepts.identify(word).concept == ""
        assert "first sense reaches no concept" in concepts.identify(word).reason
        assert resolver().resolve(word).via == ""


@pytest.mark.parametrize("word", ["dog", "bicycle", "guitar", "sauna"])
def test_words_far_from_the_household_stay_unidentified(word: str) -> None:
    found = resolver().resolve(word)
    assert (found.goal, found.via) == (word, ""), found.describe()
    assert found.skipped["wordnet"] == ("no concept identified: no lexicon concept within "
                                        "4 hypernym links")
    assert found.known  # WordNet knows the word: searched as typed, with its lemmas


def test_the_depth_limit_bounds_the_walk() -> None:
    # ficus -> fig tree -> tree -> woody plant -> vascular plant -> plant: four links.
    assert resolver(wordnet_depth=4).resolve("ficus").goal == "potted plant"
    shallow = resolver(wordnet_depth=3).resolve("ficus")
    assert shallow.via == "" and "within 3 hypernym links" in shallow.skipped["wordnet"]


def test_tag_counts_decide_which_later_senses_count(concepts: HypernymConcepts) -> None:
    senses = (Sense(1, 8), Sense(2, 2), Sense(3, 1), Sense(4, 5))
    assert concepts.considered(senses) == senses[:1]  # 2/16 < 0.2; the 4th is past 3
    assert HypernymConcepts(LexiconLayer(), WordNetLayer(), min_share=0.1).considered(
        senses) == senses[:2]
    untagged = (Sense(1, 0), Sense(2, 0), Sense(3, 0), Sense(4, 0))
    assert concepts.considered(untagged) == untagged[:3]
    with pytest.raises(ValueError, match="max_senses >= 1"):
        HypernymConcepts(LexiconLayer(), WordNetLayer(), max_senses=0)


def test_anchors_need_evidence(concepts: HypernymConcepts) -> None:
    wordnet = concepts.wordnet
    commode = [s.synset for s in wordnet.senses("commode")]
    # "commode"'s chiffonier sense is no toilet; its toilet sense holds two toilet terms.
    assert concepts.anchors.get(commode[0]) == "toilet"
    assert commode[1] not in concepts.anchors
    plant = [s.synset for s in wordnet.senses("plant")]
    assert plant[0] not in concepts.anchors  # the factory
    assert concepts.anchors[plant[1]] == "potted plant"  # above "houseplant"
