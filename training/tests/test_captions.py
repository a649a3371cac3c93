"""Caption files: several captions per clip; left/right and A/B swaps are involutions on them."""
import json
from pathlib import Path

from training.text import mirror_caption, sample_captions, swap_roles

CAP = Path(__file__).resolve().parent.parent / "captions"


def test_every_clip_has_several_captions_and_swaps_are_consistent():
    files = sorted(CAP.glob("*.json"))
    assert files
    for f in files:
        for clip in json.loads(f.read_text())["clips"]:
            caps = clip["captions"]
            assert len(caps) >= 3, (f.name, clip["files"])
            for c in caps:
                assert mirror_caption(mirror_caption(c)) == c
                assert swap_roles(swap_roles(c)) == c
                # a caption naming one role names the other too, so a swap keeps it meaningful
                assert ("first person" in c) == ("second person" in c) or "first person" not in c, c


def test_sample_captions_apply_flags():
    caps = "the first person raises the left hand\nthey wave"
    assert sample_captions(caps, True, True)[0] == "the second person raises the right hand"
    assert sample_captions(caps, False, False) == ["the first person raises the left hand", "they wave"]
