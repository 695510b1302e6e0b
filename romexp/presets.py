"""Presets (``romexp/conf/experiment/``) by name: ``romexp experiment=strato_48h``.

``config.yaml`` has the default ``experiment: null`` (after ``_self_``, so a preset's values win),
so a preset is chosen like any group option, ``experiment=NAME``, and a typo's hint
(``did you mean experiment=strato_48h?``) can be pasted. Hydra refuses ``+experiment=NAME`` once
the group is in the defaults list ("Multiple values for experiment"); the console scripts keep
that older spelling working by rewriting it (``normalize_argv``) before the checks and Hydra.
"""

from __future__ import annotations

GROUP = "experiment"


def normalize_argv(argv: list[str]) -> list[str]:
    """``+experiment=X`` (and ``++experiment=X``) -> ``experiment=X``; every other token as given."""
    out = []
    for tok in argv:
        for prefix in ("++", "+"):
            if tok.startswith(f"{prefix}{GROUP}="):
                tok = tok[len(prefix) :]
                break
        out.append(tok)
    return out


def preset_choice(choices, task_overrides=()) -> str | list[str] | None:
    """The preset(s) a job was composed with: Hydra's runtime choice, else (a list of presets,
    ``experiment=[paper_era5,paper_table]``, which Hydra leaves out of the choices) the override."""
    choice = None if choices is None else choices.get(GROUP)
    if choice is not None:
        return choice
    for tok in normalize_argv([str(t) for t in task_overrides or ()]):
        if tok.startswith(f"{GROUP}="):
            value = tok.split("=", 1)[1].strip()
            return None if value in ("", "null") else value
    return None
