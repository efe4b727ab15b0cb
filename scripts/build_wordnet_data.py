#!/usr/bin/env python3
"""Build oval_ros/data/wordnet_nouns.json.gz from the WordNet 3.0 database (run by a developer).

WordNet 3.0's licence (Princeton University) permits copying and redistribution with its
notice on every copy, so the part the goal resolver needs ships inside the package and a
default install has the WordNet layer without apt or nltk. Read from a WordNet 3.0
``dict`` directory (Debian's ``wordnet-base`` installs one at ``/usr/share/wordnet``):

- ``index.noun`` and ``index.sense``: noun lemma -> its synsets in sense order, each with
  the sense's tag count (how often the sense was tagged in the semantic concordances);
- ``data.noun``: per noun synset its lemmas, its hypernyms and instance hypernyms, and for
  a taxon of plants or animals (a genus: "ficus") its members, the kinds a common noun
  naming the taxon means ("a ficus" is a fig tree, a rubber plant...);
- ``index.verb/adj/adv`` and the ``*.exc`` files: every other lemma and irregular form,
  only for "is this an English word".

Written: one gzip'd JSON document (keys sorted, no gzip timestamp or name, so the same
input gives the same bytes) and ``WORDNET_LICENSE``, the notice from the database's own
file header. Usage: ``python scripts/build_wordnet_data.py [--source DIR] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent.parent / "oval_ros" / "data"
DATA_NAME = "wordnet_nouns.json.gz"
LICENSE_NAME = "WORDNET_LICENSE"
FORMAT = 1
_HYPERNYM_POINTERS = ("@", "@i")  # hypernym, instance hypernym
_MEMBER_POINTER = "%m"  # member meronym
_TAXON_FILES = ("05", "20")  # lexicographer files noun.animal, noun.plant
_OTHER_POS = {"verb": "verbs", "adj": "adjectives", "adv": "adverbs"}


def _records(path: Path) -> list[str]:
    """The lines of a WordNet file past its licence header (header lines start with spaces)."""
    return [ln for ln in path.read_text(encoding="utf-8").splitlines()
            if ln and not ln.startswith(" ")]


def _lemma(raw: str) -> str:
    """A lemma as the layer returns it: underscores as spaces, adjective markers dropped."""
    return raw.split("(")[0].replace("_", " ")


def licence_notice(source: Path) -> str:
    """The licence text of the database's file header (its numbered lines)."""
    lines = []
    for ln in (source / "data.noun").read_text(encoding="utf-8").splitlines():
        if not ln.startswith(" "):
            break
        lines.append(ln.strip().split(" ", 1)[1].rstrip() if " " in ln.strip() else "")
    return "\n".join(lines).strip() + "\n"


def build(source: Path) -> dict[str, object]:
    """The document the layer reads (see the module docstring)."""
    offsets: list[int] = []
    synset_lemmas: list[list[str]] = []
    pointers: list[list[int]] = []
    member_pointers: dict[int, list[int]] = {}
    for line in _records(source / "data.noun"):
        fields = line.split(" | ", 1)[0].split()
        offsets.append(int(fields[0]))
        n_words = int(fields[3], 16)
        synset_lemmas.append([_lemma(fields[4 + 2 * i]) for i in range(n_words)])
        at = 4 + 2 * n_words
        n_pointers = int(fields[at])
        noun_pointers = [(fields[at + 1 + 4 * i], int(fields[at + 2 + 4 * i]))
                         for i in range(n_pointers) if fields[at + 3 + 4 * i] == "n"]
        pointers.append([o for sym, o in noun_pointers if sym in _HYPERNYM_POINTERS])
        members = [o for sym, o in noun_pointers if sym == _MEMBER_POINTER]
        if members and fields[1] in _TAXON_FILES:
            member_pointers[len(offsets) - 1] = members
    index_of = {off: i for i, off in enumerate(offsets)}
    hypernyms = [sorted(index_of[o] for o in ptrs) for ptrs in pointers]
    taxon_members = {str(i): sorted(index_of[o] for o in ms)
                     for i, ms in member_pointers.items()}
    tags: dict[tuple[str, int], int] = {}
    for line in _records(source / "index.sense"):
        key, offset, _number, count = line.split()
        lemma, rest = key.split("%", 1)
        if rest.startswith("1:"):  # ss_type 1: noun
            tags[(lemma, int(offset))] = int(count)
    senses: dict[str, list[list[int]]] = {}
    for line in _records(source / "index.noun"):
        fields = line.split()
        n_synsets, n_pointers = int(fields[2]), int(fields[3])
        synsets = [int(o) for o in fields[6 + n_pointers: 6 + n_pointers + n_synsets]]
        senses[_lemma(fields[0])] = [[index_of[o], tags.get((fields[0], o), 0)]
                                     for o in synsets]
    doc: dict[str, object] = {
        "format": FORMAT,
        "source": "WordNet 3.0, Princeton University (see WORDNET_LICENSE)",
        "senses": senses,
        "synsets": synset_lemmas,
        "hypernyms": hypernyms,
        "members": taxon_members,
    }
    for pos, key in _OTHER_POS.items():
        doc[key] = sorted({_lemma(ln.split()[0]) for ln in _records(source / f"index.{pos}")})
    doc["exceptions"] = sorted({_lemma(ln.split()[0]) for pos in ("noun", *_OTHER_POS)
                                for ln in _records(source / f"{pos}.exc")})
    return doc


def write(doc: dict[str, object], out: Path) -> None:
    """Gzip'd JSON with no timestamp or file name in the header: reproducible bytes."""
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    buffer = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buffer, compresslevel=9,
                       mtime=0) as f:
        f.write(text.encode("utf-8"))
    out.write_bytes(buffer.getvalue())


def main() -> None:
    """Build the data file and the licence next to it."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--source", type=Path, default=Path("/usr/share/wordnet"),
                        help="WordNet 3.0 dict directory (default: Debian's wordnet-base)")
    parser.add_argument("--out", type=Path, default=DATA_DIR, help="output directory")
    args = parser.parse_args()
    for name in ("index.noun", "data.noun", "index.sense"):
        if not (args.source / name).is_file():
            raise SystemExit(f"no {args.source / name}: apt-get install wordnet-base "
                             "wordnet-sense-index, or pass --source")
    write(build(args.source), args.out / DATA_NAME)
    (args.out / LICENSE_NAME).write_text(licence_notice(args.source), encoding="utf-8")
    size = (args.out / DATA_NAME).stat().st_size
    print(f"wrote {args.out / DATA_NAME} ({size / 1e6:.2f} MB) and {LICENSE_NAME}")


if __name__ == "__main__":
    main()
