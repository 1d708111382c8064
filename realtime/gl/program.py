"""GLSL program loading: ``#include`` expansion, injected ``#define``s, and error lines mapped to files.

Shaders live as ``.glsl`` files in ``realtime/shaders``. A source may ``#include "name.glsl"`` (resolved
in the same folder, each file at most once per stage, recursively). The expanded text is one string
whose physical line ``i`` is recorded in a line map as ``(file, line)``; compiler and linker messages
(Mesa ``0:LINE(COL):``, NVIDIA ``0(LINE) :``) are rewritten through that map, so a
:class:`~realtime.errors.ShaderError` names the ``.glsl`` file and line the author wrote. The map is a
table rather than ``#line`` directives with source-string numbers because Mesa reports string 0 for every
``#line N S`` (checked on Mesa 22.3.6) and drivers disagree about ``#line`` counting before GLSL 3.30.

Numbers that Python also holds reach the shader as ``#define``s (inserted after ``#version``) or
uniforms, never as literals in the ``.glsl`` file.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import ShaderError

SHADER_DIR = Path(__file__).resolve().parent.parent / "shaders"

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_VERSION = re.compile(r"^\s*#\s*version\b")
# "0:12(5): error: ..." (Mesa) or "0(12) : error C0000: ..." (NVIDIA) or "ERROR: 0:12: ..." (others)
_LOG_LINE = re.compile(r"(?P<pre>^|\bERROR:\s*|\bWARNING:\s*)(?P<src>\d+)(?::(?P<l1>\d+)|\((?P<l2>\d+)\))")


@dataclass(frozen=True)
class ShaderSource:
    """An expanded shader stage: the text handed to GL and, per physical line, its (file, line)."""

    text: str
    line_map: tuple[tuple[str, int], ...]
    path: str

    def where(self, line: int) -> tuple[str, int]:
        """The (file, line) of physical line ``line`` (1-based) of :attr:`text`."""
        if 1 <= line <= len(self.line_map):
            return self.line_map[line - 1]
        return (self.path, line)

    def map_log(self, log: str) -> str:
        """Rewrite a compiler log so that each ``src:line`` reference names the ``.glsl`` file and line."""

        def sub(m: re.Match) -> str:
            line = int(m.group("l1") or m.group("l2"))
            f, ln = self.where(line)
            return f"{m.group('pre')}{f}:{ln}"

        return "\n".join(_LOG_LINE.sub(sub, s, count=1) for s in log.splitlines())


def _rel(p: Path) -> str:
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def format_define(value) -> str:
    """A Python value as GLSL literal text (floats always with a decimal point or exponent)."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(float(value)) if ("e" in repr(value) or "." in repr(value)) else f"{value!r}.0"
    return str(value)


def expand(path: str | Path, defines: dict | None = None, search: Path | None = None) -> ShaderSource:
    """Read a shader file, insert ``defines`` after ``#version``, expand includes, build the line map.

    Raises
    ------
    ShaderError
        The file or an included file is missing, an include is circular, or ``#version`` is not the
        first directive of the top-level file.
    """
    p = Path(path)
    if not p.is_absolute():
        p = (search or SHADER_DIR) / p
    lines: list[str] = []
    where: list[tuple[str, int]] = []
    seen: set[Path] = set()

    def read(f: Path, origin: tuple[str, int] | None) -> list[str]:
        try:
            return f.read_text(encoding="utf-8").splitlines()
        except FileNotFoundError:
            at = f" (included from {origin[0]}:{origin[1]})" if origin else ""
            raise ShaderError(f"{_rel(f)}: shader file not found{at}") from None
        except (OSError, UnicodeDecodeError) as e:
            raise ShaderError(f"{_rel(f)}: cannot read shader file: {e}") from None

    def emit(f: Path, stack: tuple[Path, ...], origin: tuple[str, int] | None, top: bool) -> None:
        name = _rel(f)
        src = read(f, origin)
        version_done = not top
        for i, raw in enumerate(src, 1):
            if top and not version_done and raw.strip() and not raw.strip().startswith("//"):
                if not _VERSION.match(raw):
                    raise ShaderError(f"{name}:{i}: the first directive must be #version")
                lines.append(raw)
                where.append((name, i))
                for k, v in (defines or {}).items():
                    lines.append(f"#define {k} {format_define(v)}")
                    where.append(("<defines>", len(lines)))
                version_done = True
                continue
            m = _INCLUDE.match(raw)
            if m:
                inc = (f.parent / m.group(1)).resolve()
                if inc in stack:
                    raise ShaderError(f"{name}:{i}: circular #include of {m.group(1)}")
                if inc not in seen:  # each file once (include guard semantics)
                    seen.add(inc)
                    emit(inc, stack + (inc,), (name, i), False)
                lines.append(f"// end of {m.group(1)}")
                where.append((name, i))
                continue
            if _VERSION.match(raw) and not top:
                raise ShaderError(f"{name}:{i}: #version in an included file")
            lines.append(raw)
            where.append((name, i))

    root = p.resolve()
    seen.add(root)
    emit(root, (root,), None, True)
    return ShaderSource("\n".join(lines) + "\n", tuple(where), _rel(root))


def _first_error(mapped: str) -> str:
    for s in mapped.splitlines():
        if "error" in s.lower():
            return s.strip()
    for s in mapped.splitlines():
        if s.strip() and not set(s.strip()) <= {"="}:
            return s.strip()
    return mapped.strip()


def build_program(ctx, vertex: str | Path, fragment: str | Path | None = None, *,
                  defines: dict | None = None, varyings: tuple[str, ...] = (),
                  search: Path | None = None):
    """Compile and link a program from ``.glsl`` files (fragment may be None for transform feedback).

    Raises
    ------
    ShaderError
        Compilation or linking failed; the message's first line names the ``.glsl`` file and line of
        the first error, the rest is the driver's log with every line reference mapped to its file.
    """
    import moderngl

    vs = expand(vertex, defines, search)
    fs = expand(fragment, defines, search) if fragment is not None else None
    kw = {"vertex_shader": vs.text}
    if fs is not None:
        kw["fragment_shader"] = fs.text
    if varyings:
        kw["varyings"] = list(varyings)
        kw["varyings_capture_mode"] = "interleaved"
    try:
        return ctx.program(**kw)
    except moderngl.Error as e:
        log = str(e)
        # moderngl's log names the failing stage ("vertex_shader" / "fragment_shader" / "Program").
        stage = fs if (fs is not None and "fragment_shader" in log) else vs
        mapped = stage.map_log(log) if ("vertex_shader" in log or "fragment_shader" in log) else log
        kind = "link" if "Linker" in log else "compile"
        files = vs.path + (f" + {fs.path}" if fs is not None else "")
        head = _first_error(mapped.split("\n", 1)[1] if "\n" in mapped else mapped)
        if kind == "link":
            head = f"{files}: link error: {head}"
        raise ShaderError(f"{head}\nGLSL {kind} failed for {files}:\n{mapped}") from None
