"""Writing a configuration back as readable TOML, in the words of the one it was copied from.

:func:`config_text` is what ``hydronav simulate`` (``config.toml``) and
``hydronav init`` write: the layout of :mod:`smoother.config.toml_text`, and
where the configuration was copied from a file (``template``), that file's
text, units and comments wherever the copy means the same.
"""

from __future__ import annotations

from typing import Any

from smoother.config.loader import config_to_toml_dict, parse_config
from smoother.config.model import Config
from smoother.config.toml_text import dumps
from smoother.errors import ConfigError


def config_text(
    config: Config, *, template: Config | None = None, header: str | None = None
) -> str:
    """TOML text of ``config`` (``header``: leading comment lines), kept in ``template``'s
    words, layout and comments where they agree (:func:`config_document`)."""
    return dumps(
        config_document(config, template=template),
        template=source_text(template),
        header=header,
    )


def source_text(config: Config | None) -> str | None:
    """The text of the file ``config`` was loaded from (None without one, or unreadable)."""
    if config is None or config.source is None:
        return None
    try:
        return config.source.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def config_document(config: Config, *, template: Config | None = None) -> dict[str, Any]:
    """The TOML document of ``config`` in the words of the configuration it was copied from.

    Where a table or key of ``template`` means the same as ``config``'s (their
    :func:`config_to_toml_dict` forms are equal), the document holds
    ``template``'s own text of it (its units, diagonals, thruster defaults), so a
    writer that keeps ``template``'s comments keeps them there; elsewhere it holds
    :func:`config_to_toml_dict`'s form.
    """
    document = config_to_toml_dict(config)
    text = source_text(template)
    if template is None or text is None:
        return document
    # the words are the file's, so what they mean is the file's too: a template changed
    # after loading (dataclasses.replace keeps the file's raw document) must not lend its
    # old text to the values it no longer has
    try:
        original = parse_config(text, source=str(template.source), path=template.source)
    except ConfigError:
        return document
    return _in_words_of(document, config_to_toml_dict(original), original.raw)


def _in_words_of(
    canonical: dict[str, Any], template_canonical: dict[str, Any], template_raw: dict[str, Any]
) -> dict[str, Any]:
    """``canonical`` with each entry equal to ``template_canonical``'s replaced by the raw
    entry of the template. A table is gone into key by key only where the template's raw
    table has no key of its own (such as ``thruster_defaults``, which other keys lean on),
    and never into a quantity (a table with a ``unit``): its number is in that unit."""
    document: dict[str, Any] = {}
    for key, value in canonical.items():
        if key in template_canonical and template_canonical[key] == value and key in template_raw:
            document[key] = template_raw[key]
            continue
        raw = template_raw.get(key)
        old = template_canonical.get(key)
        if (
            isinstance(value, dict)
            and isinstance(old, dict)
            and isinstance(raw, dict)
            and set(raw) <= set(old)
            and "unit" not in raw  # a quantity's number and unit go together
        ):
            document[key] = _in_words_of(value, old, raw)
        else:
            document[key] = value
    return document
