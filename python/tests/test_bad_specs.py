"""The catalogue of bad specs in tests/bad-specs/ (shared with the Rust and CLI tests): each one raises
muplace.SpecError whose message contains every `# expect:` line of the file."""

from pathlib import Path

import pytest

import muplace

CATALOGUE = Path(__file__).resolve().parents[2] / "tests" / "bad-specs"
FILES = sorted(CATALOGUE.glob("*.toml"))


def test_the_catalogue_is_there() -> None:
    assert len(FILES) >= 30


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_bad_spec_raises_spec_error_with_its_message(path: Path) -> None:
    text = path.read_text()
    expected = [line[len("# expect: "):] for line in text.splitlines() if line.startswith("# expect: ")]
    assert expected, f"{path.name} has no expectation"
    with pytest.raises(muplace.SpecError) as caught:
        spec = muplace.Spec.from_toml(text, base_dir=str(CATALOGUE), name=path.name)
        if "[placement]" in text:
            spec.evaluate()
        else:
            spec.optimise(budget=200)
    message = str(caught.value)
    for e in expected:
        assert e in message, f"{path.name}: {message!r} lacks {e!r}"
