"""The built-in skill plugins of atr-tamp (package ``atr_tamp_skills``), one module each.

Each module exposes ``skill`` and is declared in the ``atr_tamp.skills`` entry-point group
of atr-tamp's ``pyproject.toml``, the same way a third-party plugin registers its skills.
"""
