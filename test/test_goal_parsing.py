"""Goal parsing and the one resolution every component uses (no ROS)."""

from __future__ import annotations

import pytest

from oval_ros.goals.parsing import parse_goal
from oval_ros.goals.resolution import PARSED, GoalResolver
from oval_ros.goals.synonyms import LexiconLayer, SynonymProvider, WordNetLayer
from sim_bridge.labeller import load_vocabulary

LEXICON = LexiconLayer()


def parsed(text: str) -> tuple[str, tuple[str, ...]]:
    p = parse_goal(text, LEXICON.knows)
    return p.head, p.modifiers


def test_possessives_name_an_owner_and_go() -> None:
    assert parsed("Bob's mug") == ("mug", ())
    assert parsed("the kids' bed") == ("bed", ())
    assert parsed("Mum’s tea cup") == ("tea cup", ())


def test_case_whitespace_punctuation_hyphens_and_plurals_are_normalised() -> None:
    assert parsed("  NIGHT-stand!! ") == ("night stand", ())
    assert parsed("cups") == ("cup", ())
    assert parsed("Remote\tControl?") == ("remote control", ())


def test_requests_and_politeness_are_stripped() -> None:
    assert parsed("please find the cup") == ("cup", ())
    assert parsed("Can you please look for a towel, thanks") == ("towel", ())
    assert parsed("where is my bed") == ("bed", ())
    assert parsed("go to the fridge please") == ("fridge", ())


def test_determiners_and_possessive_pronouns_are_dropped() -> None:
    assert parsed("a cup") == ("cup", ())
    assert parsed("my bed") == ("bed", ())
    assert parsed("this sofa") == ("sofa", ())


def test_head_is_the_longest_known_tail_and_the_rest_are_modifiers() -> None:
    assert parsed("kitchen kettle") == ("kettle", ("kitchen",))
    assert parsed("the small green desk") == ("desk", ("small", "green"))
    assert parsed("coffee table") == ("coffee table", ())  # known as a whole
    assert parsed("garden gnome") == ("gnome", ("garden",))  # unknown: the last word


def test_prepositional_phrases_keep_the_container_as_head() -> None:
    assert parsed("lamp on the desk") == ("lamp", ("desk",))  # not the desk
    assert parsed("the sofa with green cushions") == ("sofa", ("green", "cushion"))
    assert parsed("a heap of pillows") == ("pillow", ())  # a quantity names its contents
    assert parsed("case for books") == ("book case", ())  # the compound is a term
    assert parsed("a bowl full of fruit") == ("bowl", ("fruit",))
    assert parsed("chest of drawers") == ("chest of drawer", ())  # a term spanning "of"
    assert parsed("the kettle") == ("kettle", ())  # no preposition: rule 5 alone
    assert parsed("of") == ("of", ())  # a lone word is its own head
    assert parsed("built-in oven") == ("oven", ("builtin",))  # a modifier, not a phrase


def test_nothing_left_gives_no_head() -> None:
    assert parsed("please find the") == ("", ())
    assert parsed("   ") == ("", ())


def test_wc_and_toilet_resolve_to_one_goal_with_one_term_order() -> None:
    resolver = GoalResolver()
    a, b, c = resolver.resolve("WC"), resolver.resolve("toilet"), resolver.resolve("a lavatory")
    assert a.goal == b.goal == c.goal == "toilet"
    assert a.terms == b.terms == c.terms and "wc" in a.synonyms
    assert a.sources["wc"] == "lexicon" and a.known
    assert "'WC' -> 'toilet'" in a.describe()


def test_modifiers_stay_preferences_and_unknown_goals_are_flagged() -> None:
    resolver = GoalResolver()
    kettle = resolver.resolve("kitchen kettle")
    assert kettle.goal == "kettle" and kettle.modifiers == ("kitchen",)
    gnome = resolver.resolve("garden gnome")
    assert gnome.goal == "gnome" and gnome.synonyms == () and not gnome.known
    assert gnome.sources == {"gnome": PARSED}
    assert "unknown to every layer" in gnome.describe()
    assert resolver.resolve("please").goal == "" and resolver.resolve("please").terms == ()


@pytest.mark.parametrize("category", load_vocabulary().categories)
def test_every_simulator_category_resolves_as_the_query_did(category: str) -> None:
    """Category names keep their terms exactly (the benchmark's runs do not change)."""
    resolved = GoalResolver().resolve(category)
    old = SynonymProvider().expand(category)
    assert (resolved.goal, resolved.synonyms) == (old.goal, old.synonyms)


def test_head_search_is_bounded_for_a_very_long_text() -> None:
    calls: list[str] = []

    def known(phrase: str) -> bool:
        calls.append(phrase)
        return phrase == "cup"

    p = parse_goal("green " * 100_000 + "cup", known)
    assert p.head == "cup" and len(p.modifiers) == 100_000 and len(calls) <= 6


def test_dotted_abbreviations_and_closed_compounds() -> None:
    assert parsed("the T.V.") == ("tv", ())
    assert parsed("W.C. please") == ("wc", ())
    assert parsed("micro-wave") == ("microwave", ())
    assert parsed("big lap top") == ("laptop", ("big",))


def test_typing_mistakes_resolve_through_the_spelling_layer() -> None:
    resolver = GoalResolver(spelling=True)
    toilet = resolver.resolve("toliet")
    assert (toilet.goal, toilet.via, toilet.corrected) == ("toilet", "spelling", "toilet")
    assert toilet.terms == resolver.resolve("toilet").terms
    assert "via spelling from 'toilet'" in toilet.describe()
    assert resolver.resolve("remote contrl").goal == "remote control"
    # Substitutions and short words stay as typed: they make real words of real words.
    assert resolver.resolve("chain").goal == "chain"
    assert resolver.resolve("cap").goal == "cap"
    assert GoalResolver(spelling=False).resolve("toliet").goal == "toliet"
    # The modifiers are those of the corrected text, and the search carries them.
    room = resolver.search("bathrom toliet")
    assert room.terms[0] == "toilet" and room.modifiers == ("bathroom",), room.describe()


def test_wordnet_identifies_the_concept_and_the_search_is_the_concepts() -> None:
    resolver = GoalResolver(SynonymProvider(extra_layers=[WordNetLayer()]), spelling=False)
    # WordNet's "loo": water closet, closet, W.C., loo; "closet" is also a wardrobe word,
    # but only "water closet" is a sense of the toilet concept.
    loo = resolver.resolve("the loo")
    assert (loo.goal, loo.via) == ("toilet", "wordnet")
    # The lemmas identify the concept; the search is the concept's, as for "toilet" itself
    # ("john"'s "pot" would send the robot to plants).
    john = resolver.resolve("john")
    assert john.via == "wordnet" and john.terms == loo.terms
    assert john.terms == GoalResolver(spelling=False).resolve("toilet").terms
