"""
Read a YAML file the user gave, with one clear reason for every way it can be wrong.

Not UTF-8 text (a binary file, a latin-1 comment), nesting deeper than a parser's stack
(``[[[[...]]]]`` 20 000 deep), not YAML, not readable: each is a :class:`YamlFileError`
naming the file and what is wrong, never a traceback.
"""

from typing import Any

import yaml


class YamlFileError(ValueError):
    """A YAML file that cannot be read; the message names the file and the reason."""

    def __init__(self, source: str, reason: str):
        self.source = source
        self.reason = reason
        super().__init__(f'{source}: {reason}')


def load_yaml_text(text: str, source: str) -> Any:
    """Parse YAML text; :class:`YamlFileError` for invalid or too deeply nested YAML."""
    try:
        return yaml.safe_load(text)
    except RecursionError:
        raise YamlFileError(source, 'nested too deeply to be a world or parameter '
                            'file') from None
    except yaml.YAMLError as e:
        mark = getattr(e, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise YamlFileError(source, f'not valid YAML{where} '
                            f'({getattr(e, "problem", None) or e})') from None


def read_text(path: str, source: str) -> str:
    """Read a UTF-8 text file; :class:`YamlFileError` if unreadable or not UTF-8."""
    try:
        with open(path, 'rb') as f:
            data = f.read()
    except OSError as e:
        raise YamlFileError(source, f'cannot read: {e.strerror or e}') from None
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as e:
        raise YamlFileError(source, f'not UTF-8 text (byte 0x{data[e.start]:02x} at '
                            f'offset {e.start}); save it as UTF-8') from None


def load_yaml_file(path: str) -> Any:
    """Read and parse one YAML file (see the module docstring)."""
    return load_yaml_text(read_text(path, path), path)


__all__ = ['load_yaml_file', 'load_yaml_text', 'read_text', 'YamlFileError']
