"""The refusal benchmark and the bounded-loading tests send the same costly documents, built once."""

from __future__ import annotations

from tests.security import big_documents


def test_the_benchmark_builds_its_documents_with_the_tests_builders():
    from bench import load_refusals

    for name in ("one_group", "text_bomb", "text_doc"):
        assert getattr(load_refusals, name) is getattr(big_documents, name), name
    assert load_refusals.CASES["20 keys x 200-char text"]() == big_documents.text_bomb(keys=20, chars=200)
