"""app/errors.py's redactor: apostrophes are not quotes; real quoted excerpts and paths are still cut."""
from pathlib import Path

from app.errors import Redactor

REDACT = Redactor(Path("/srv/axleload-data"))


def test_apostrophes_are_kept_whole():
    for text in (("Accelerometers A1, A2, A3 cannot tell mode 1 from mode 2: the bridge's first torsion mode and "
                  "the deck's width need one more off their line"),
                 "the lanes' axles do not pass the detectors' positions; move them onto the lanes' paths",
                 "'sensors' needs accelerometers on the bridge's deck, not on its supports"):
        assert REDACT(text) == text


def test_quoted_excerpts_are_still_cut():
    assert REDACT("row 3: cell 'abcdefghijklmnopqrstuvwxyz0123' is not a number") == \
        "row 3: cell 'abcdefghijklmnopqrst…' is not a number"
    # an apostrophe inside a quoted excerpt does not end it, nor one before the excerpt start one
    assert REDACT("the bridge's file has 'a long excerpt that isn't short at all' in it") == \
        "the bridge's file has 'a long excerpt that …' in it"
    assert REDACT("No such file or directory: '/srv/axleload-data/modes/m.json' nor '/etc/shadow'") == \
        "No such file or directory: 'modes/m.json' nor '<path>'"
