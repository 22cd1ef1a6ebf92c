"""A mixin that gives a configuration dataclass its TOML and dict reading and writing."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Self

from tomlconfig.errors import ConfigError
from tomlconfig.mapping import from_dict, replace_path, to_dict
from tomlconfig.writer import dumps_toml

__all__ = ["TomlConfig"]


class TomlConfig:
    """Reading, writing and editing for a frozen configuration dataclass.

    Subclasses read a document through :meth:`from_document` (by default the document is the
    configuration's own table); override it to read, say, one table of a larger file.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> from tomlconfig import check_fields, setting
    >>> @dataclass(frozen=True)
    ... class Bus(TomlConfig):
    ...     mass: float = setting(20.0, gt=0)
    ...     def __post_init__(self):
    ...         check_fields(self)
    >>> Bus.from_toml_text("mass = 25").mass
    25.0
    >>> Bus.from_toml_text(Bus(mass=3.5).to_toml()) == Bus(mass=3.5)
    True
    >>> Bus().with_value("mass", 1.0).mass
    1.0
    """

    @classmethod
    def from_document(cls, document: dict[str, Any]) -> Self:
        """Build from a parsed TOML document (absent keys keep their defaults)."""
        return from_dict(cls, document)

    @classmethod
    def from_dict(cls, mapping: dict[str, Any]) -> Self:
        """Build from a nested mapping (absent keys keep their defaults; unknown keys raise)."""
        return from_dict(cls, mapping)

    @classmethod
    def from_toml_text(cls, text: str, source: str = "the text") -> Self:
        """Build from TOML text; ``source`` names it in the error when it is not valid TOML."""
        try:
            document = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ConfigError("", f"{source} is not valid TOML: {err}") from None
        except RecursionError:
            raise ConfigError("", f"{source} nests arrays or tables too deeply (a study "
                                  "needs a few levels)") from None
        except ValueError as err:  # e.g. an integer of more than 4300 digits
            raise ConfigError("", f"{source} holds a value TOML reading refuses: {err}") from None
        try:
            return cls.from_document(document)
        except RecursionError:
            raise ConfigError("", f"{source} nests values too deeply (a study needs a few "
                                  "levels)") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> Self:
        """Read a TOML file.

        Raises
        ------
        ConfigError
            If the file is missing, is not valid TOML, or holds a bad value.
        """
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as err:
            raise ConfigError("", f"cannot read config file {path}: {err.strerror}") from None
        except UnicodeDecodeError as err:
            raise ConfigError("", f"config file {path} is not UTF-8 text ({err.reason} at byte "
                                  f"{err.start})") from None
        return cls.from_toml_text(text, source=str(path))

    def to_dict(self) -> dict[str, Any]:
        """Return the configuration as a nested dict of plain values."""
        return to_dict(self)

    def to_toml(self) -> str:
        """Return the configuration as TOML text that :meth:`from_toml` reads back exactly."""
        return dumps_toml(self.to_dict())

    def with_value(self, path: str, value: Any) -> Self:
        """Return a copy with the field at a dotted path (``wheels[0].mass``) set and checked."""
        return replace_path(self, path, value)
