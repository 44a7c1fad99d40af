"""Content types follow a model into its context (the data migrations ``<context>`` 0002).

The contexts (docs/CHANGELOG.md) gave 30 models a new app label while their tables, rows
and audit labels stayed. What refers to a model by its content type (permissions, admin log
entries) keeps pointing at it once the content type row carries the new label.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

__all__ = ["content_type_mover"]


def content_type_mover(
    context: str, moves: Mapping[str, str], *, back: bool = False
) -> Callable[..., None]:
    """A ``RunPython`` function renaming the content type of each ``model → former app``
    of ``moves`` to ``context`` (``back``: the reverse). A model whose content type already
    carries the target label (a database created after the move) is left as it is."""

    def run(apps, schema_editor) -> None:
        content_type = apps.get_model("contenttypes", "ContentType")
        rows = content_type.objects.using(schema_editor.connection.alias)
        for model, former in moves.items():
            old, new = (context, former) if back else (former, context)
            if rows.filter(app_label=new, model=model).exists():
                continue
            rows.filter(app_label=old, model=model).update(app_label=new)

    return run
