"""docs/interfaces.md: its generated tables follow the code, and a stale one is caught."""

from __future__ import annotations

from pathlib import Path

from robotctl import docgen
from runtime import keys

DOC = Path(__file__).resolve().parents[2] / "docs" / "interfaces.md"


def test_generated_tables_are_current():
    text = DOC.read_text()
    assert docgen.render(text) == text, "docs/interfaces.md is stale: run `make docs`"


def test_a_new_key_makes_the_docs_stale(tmp_path, monkeypatch):
    stale = tmp_path / "interfaces.md"
    stale.write_text(DOC.read_text())
    extra = keys.KeySpec("robot/example/new", keys.Kind.TOPIC, None, "example", doc="a key nobody documented")
    monkeypatch.setattr(keys, "REGISTRY", (*keys.REGISTRY, extra))
    monkeypatch.setattr(docgen, "BLOCKS", (("bus keys", "services/runtime/keys.py",
                                            lambda: docgen.key_table(keys.REGISTRY)), docgen.BLOCKS[1]))
    assert docgen.main([str(stale), "--check"]) == 1
    assert docgen.main([str(stale)]) == 0
    assert "`robot/example/new`" in stale.read_text()
    assert docgen.main([str(stale), "--check"]) == 0
