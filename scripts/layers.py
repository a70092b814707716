#!/usr/bin/env python3
"""Enforce the layer order of the geolab crate: a module may only name the modules below it,
and only the outside crates its layer allows.

Every `crate::NAME` path in src/ (use lines, grouped `use crate::{a, b::{c}}` imports,
inline paths) is checked against LAYERS, and every path that starts with the name of a
dependency in Cargo.toml (`egui::Ui`, `use candle_core::DType`) against CRATES. Comments,
string and char literals and `#[cfg(test)]` items do not count: tests may reach across
layers, the library may not.
`super::super` is refused outright (write a `crate::` path, so that this script sees it).
Rust has no such rule of its own, so without this check a convenient import can quietly
turn the layers into a tangle; it is cheaper to refuse it when it is one line.

    python3 scripts/layers.py              # check src/, exit 1 on any violation
    python3 scripts/layers.py --self-test  # check this script on built-in snippets
"""

import re
import sys
from pathlib import Path

# Module -> the crate modules it may import, in layer order (its own module is always allowed).
# Mirrors the "may import" column of the team's design notes (../shared/DESIGN.md, beside
# the project) and the table in src/lib.rs, in the layer order:
# math (with atomic writes) → mesh → primitives → geometry → spatial → sdf →
# physics, neural → lessons → report → app, cli.
# A module may be named here before it exists; a module that exists must be named here.
LAYERS = {
    "math": [],
    "atomic": ["math"],
    "memory": ["math"],
    "platform": [],
    "mesh": ["math", "atomic", "memory"],
    "primitives": ["math"],
    "geometry": ["math", "atomic", "mesh"],
    "spatial": ["math", "mesh", "primitives"],
    "sdf": ["math", "atomic", "memory", "mesh", "primitives", "spatial"],
    "physics": ["math", "atomic", "memory", "mesh", "primitives", "geometry", "spatial", "sdf"],
    "neural": ["math", "atomic", "memory", "mesh", "primitives", "geometry", "spatial", "sdf"],
    "lessons": ["math", "atomic", "memory", "mesh", "primitives", "geometry", "spatial", "sdf",
                "physics", "neural"],
    "report": ["math", "atomic", "memory", "mesh", "lessons"],
    "app": ["math", "atomic", "memory", "mesh", "lessons", "report"],
    "cli": ["math", "atomic", "memory", "mesh", "primitives", "geometry", "spatial", "sdf", "physics",
            "neural", "lessons", "report", "app"],
}
# The platform seam (the clock, whether threads exist) sits under every layer: every
# module may take its clock from it.
for _module, _below in LAYERS.items():
    if _module not in ("math", "platform"):
        _below.append("platform")

# Module -> the outside crates (Cargo.toml [dependencies], `-` written `_`) it may name,
# besides those of ANY_LAYER. A crate joins a layer by one line; a dependency named in no
# list is refused wherever it appears. The UI toolkit (egui, eframe, wgpu, their plots,
# markdown and file dialogs) lives in `app` alone; candle in `neural` alone; the command
# line's parser, progress bars and Ctrl-C in `cli` alone.
ANY_LAYER = ["thiserror", "serde", "rayon", "bytemuck"]
CRATES = {
    "math": ["glam"],
    "atomic": [],
    "memory": [],
    "platform": ["web_time", "thread_priority"],
    "mesh": [],
    "primitives": [],
    "geometry": ["nalgebra", "nalgebra_sparse"],
    "spatial": ["kiddo"],
    "sdf": ["csv"],
    "physics": ["nalgebra", "pulp", "toml"],
    "neural": ["candle_core", "candle_nn", "pulp", "safetensors"],
    "lessons": [],
    "report": ["csv", "serde_json", "plotters", "image", "epaint_default_fonts", "base64"],
    # glam for the viewport's f32 matrices (geometry stays in math's f64 vocabulary).
    "app": ["anyhow", "eframe", "egui", "egui_commonmark", "egui_plot", "egui_wgpu", "wgpu",
            "glam", "image", "rfd", "zip", "percent_encoding", "wasm_bindgen", "wasm_bindgen_futures", "web_sys",
            "js_sys"],
    "cli": ["anyhow", "clap", "csv", "ctrlc", "indicatif", "serde_json"],
}
# (module, crate module) -> the only names the module may take from it: the command line
# reaches the app only to launch the window (`geolab gui`, its `--at`) and to time runs
# in it (`geolab bench gui`).
LIMITED = {("cli", "app"): {"GuiOptions", "run", "time_runs", "TimelineAt"}}
# Root-level re-exports (lib.rs `pub use`) and the module they belong to.
REEXPORTS = {"write_atomic": "atomic", "output_kind": "atomic", "OutputKind": "atomic",
             "read_capped": "atomic", "MAX_NAME_BYTES": "atomic",
             "create_dir_all": "atomic", "take_written": "atomic", "read_written": "atomic", "open_file": "atomic", "file_metadata": "atomic",
             "check_memory": "memory", "memory_limit": "memory", "set_memory_limit": "memory",
             "parse_gigabytes": "memory", "bytes_for": "memory", "MemoryError": "memory",
             "DEFAULT_MEMORY_LIMIT": "memory", "MEMORY_LIMIT_VAR": "memory",
             "id_enum": "math"}  # `#[macro_export]` puts the macro at the root
EXEMPT = {"lib.rs", "main.rs"}  # the crate root: it names every module

RAW_STRING = re.compile(r'[bc]?r(#*)"')  # r"..", r#".."#, br"..", cr".."
CHAR = re.compile(r"'(?:\\(?:x[0-9a-fA-F]{2}|u\{[0-9a-fA-F_]{1,6}\}|.)|[^\\'\n])'")
CFG_TEST = re.compile(r"#\s*\[\s*cfg\s*\(\s*test\s*\)\s*\]")
ATTRIBUTE = re.compile(r"\s*#\s*!?\s*\[")
PATH = re.compile(r"\b(crate|super)\s*::\s*(\{|\*|\w+)")
OUTSIDE = re.compile(r"(?<![\w:])([a-z_][a-z0-9_]*)\s*::")  # a path's first name
LIMITED_PATH = re.compile(r"\bcrate\s*::\s*(\w+)\s*::\s*(\w+)")
GROUP_ITEM = re.compile(r"\s*(\w+|\*)")


def blank(text):
    """Spaces for everything but newlines, so that offsets and line numbers survive."""
    return re.sub(r"[^\n]", " ", text)


def strip_literals(src):
    """Blank out comments (nested /* */ too), strings, raw strings and char literals."""
    out, i, n = [], 0, len(src)
    while i < n:
        end = None
        if src.startswith("//", i):
            end = src.find("\n", i) % (n + 1)  # -1 (no newline) becomes n
        elif src.startswith("/*", i):
            depth, end = 1, i + 2
            while end < n and depth:
                step = src[end:end + 2]
                depth += (step == "/*") - (step == "*/")
                end += 2 if step in ("/*", "*/") else 1
        elif src[i] == '"':
            end = i + 1
            while end < n and src[end] != '"':
                end += 2 if src[end] == "\\" else 1
            end += 1
        elif src[i] in "bcr" and not (i and (src[i - 1].isalnum() or src[i - 1] == "_")) \
                and (m := RAW_STRING.match(src, i)):
            close = src.find('"' + m[1], m.end())
            end = n if close < 0 else close + 1 + len(m[1])
        elif src[i] == "'" and (m := CHAR.match(src, i)):  # not a lifetime or label
            end = m.end()
        if end is None:
            out.append(src[i])
            i += 1
        else:
            out.append(blank(src[i:end]))
            i = end
    return "".join(out)


def closing(code, j):
    """Index just past the bracket that closes the one opened at code[j]."""
    depth = 0
    while j < len(code):
        depth += (code[j] in "([{") - (code[j] in ")]}")
        j += 1
        if depth == 0:
            break
    return j


def drop_cfg_test(code):
    """Blank every `#[cfg(test)]` item: its attributes, then up to `;` or its `{...}` body."""
    while m := CFG_TEST.search(code):
        j = m.end()
        while a := ATTRIBUTE.match(code, j):  # more attributes on the same item
            j = closing(code, a.end() - 1)
        while j < len(code) and code[j] not in ";{":
            j = closing(code, j) if code[j] in "([" else j + 1
        j = closing(code, j) if j < len(code) and code[j] == "{" else j + 1
        code = code[:m.start()] + blank(code[m.start():j]) + code[j:]
    return code


def crate_paths(code, top_level=False):
    """(offset, first name after `crate::`) for each crate path; a group gives each name.
    In a module's top file (`src/m.rs`, `src/m/mod.rs`) `super::` is the crate root."""
    for m in PATH.finditer(code):
        if m[1] == "super" and m[2] == "super":
            yield m.start(), "super::super"
        elif m[1] == "super" and not top_level:
            continue  # the file's own module
        elif m[2] != "{":
            yield m.start(2), m[2]
        else:
            depth, start = 0, m.end()
            for j in range(m.end(), len(code)):
                ch = code[j]
                if ch == "{":
                    depth += 1
                elif ch == "}" and depth:
                    depth -= 1
                elif ch in ",}" and not depth:  # end of a top-level item of the group
                    item = GROUP_ITEM.match(code, start)
                    if item and item[1] != "self" and item.end() <= j:
                        yield item.start(1), item[1]
                    if ch == "}":
                        break
                    start = j + 1


def dependencies(manifest):
    """The crate names of Cargo.toml's [dependencies] (`-` as `_`)."""
    import tomllib
    with open(manifest, "rb") as f:
        table = tomllib.load(f).get("dependencies", {})
    return {name.replace("-", "_") for name in table}


def check(module, src, top_level=False, outside=frozenset()):
    """Number of crate paths in one file of `module`, and its (line, message) problems;
    `top_level` for the module's top file, where `super::` names the crate root;
    `outside` the dependencies' crate names."""
    code = drop_cfg_test(strip_literals(src))
    allowed = LAYERS[module]
    count, problems = 0, []
    crates = set(ANY_LAYER) | set(CRATES.get(module, []))
    for m in OUTSIDE.finditer(code):
        name = m[1]
        count += name in outside
        if name in outside and name not in crates:
            line = code.count("\n", 0, m.start()) + 1
            problems.append((line, f"module `{module}` names the crate `{name}` (its layer "
                                   f"may name: {', '.join(sorted(crates))}; see CRATES in "
                                   "scripts/layers.py)"))
    for m in LIMITED_PATH.finditer(code):
        names = LIMITED.get((module, m[1]))
        if names is not None and m[2] not in names:
            line = code.count("\n", 0, m.start()) + 1
            problems.append((line, f"module `{module}` may take only {', '.join(sorted(names))} "
                                   f"from `crate::{m[1]}`, not `{m[2]}`"))
    for offset, name in crate_paths(code, top_level):
        line = code.count("\n", 0, offset) + 1
        count += 1
        target = REEXPORTS.get(name, name)
        if name == "super::super":
            problems.append((line, "`super::super` climbs toward the crate root: "
                                   "write the path as `crate::...`"))
        elif target not in LAYERS:
            problems.append((line, f"unknown crate path `crate::{name}` (not a module in "
                                   "the layer table of scripts/layers.py)"))
        elif target != module and target not in allowed:
            problems.append((line, f"module `{module}` imports `crate::{name}` "
                                   f"(allowed: {', '.join(allowed)})"))
    return count, problems


def main():
    root = Path(__file__).resolve().parent.parent
    src = root / "src"
    outside = dependencies(root / "Cargo.toml")
    files, paths, problems, unknown = 0, 0, [], set()
    for path in sorted(src.rglob("*.rs")):
        rel = path.relative_to(src)
        if rel.as_posix() in EXEMPT:
            continue
        module = rel.parts[0].removesuffix(".rs")
        if module not in LAYERS:
            if module not in unknown:
                unknown.add(module)
                problems.append(f"src/{rel.parts[0]}: module `{module}` is not in the "
                                "layer table of scripts/layers.py")
            continue
        top_level = len(rel.parts) == 1 or (len(rel.parts) == 2 and rel.name == "mod.rs")
        count, found = check(module, path.read_text(encoding="utf-8"), top_level, outside)
        files, paths = files + 1, paths + count
        problems += [f"src/{rel.as_posix()}:{line}: {message}" for line, message in found]
    for problem in problems:
        print(problem)
    if problems:
        return 1
    print(f"layer order: {files} files, {paths} crate and outside-crate paths checked, "
          "all allowed")
    return 0


SELF_TESTS = [  # (module, snippet, [(line, part of the message)][, top-level file]);
    # no entry: no problem. In a module's top file, `super::` is the crate root.
    ("app", "use super::sdf::Signer;\nuse super::lessons::X;\n", [(1, "`crate::sdf`")], True),
    ("app", "use super::sdf::Signer;\n", [], False),
    ("spatial", "use crate::math::DVec3;\nuse crate::sdf::Signer;\n", [(2, "`crate::sdf`")]),
    ("spatial", "use crate::{\n    mesh::TriMesh,\n    sdf::{Sign,\n        Signer},\n"
                "    math,\n};\n", [(3, "`crate::sdf`")]),
    ("app", "let r = signer.crossings(p, crate::sdf::PARITY_RAY);", [(1, "`crate::sdf`")]),
    ("spatial", "fn f() {}\n#[cfg(test)]\nmod tests {\n    use crate::sdf::X;\n"
                "    fn g() { if a { crate::sdf::y() } }\n}\nuse crate::sdf::Z;\n",
     [(7, "`crate::sdf`")]),
    ("spatial", "#[cfg(test)]\nuse crate::sdf::X;\n#[cfg(test)]\n#[allow(dead_code)]\n"
                "fn g() -> [u8; 2] { crate::sdf::y() }\n#[cfg(test)]\nimpl A { fn b() {} }\n"
                "use crate::sdf::Z;\n", [(8, "`crate::sdf`")]),
    ("spatial", "// crate::sdf\n/* a /* crate::sdf */ crate::sdf */ /// [x](crate::sdf)\n"
                "let s = \"crate::sdf \\\" crate::sdf\"; let c = '\"'; crate::sdf::A;\n",
     [(3, "`crate::sdf`")]),
    ("spatial", "let s = r#\"crate::sdf \" crate::sdf\"#;\nlet b = br\"crate::sdf\";\n"
                "let t = b\"crate::sdf\"; crate::sdf::A;\n", [(3, "`crate::sdf`")]),
    ("spatial", "fn f<'a>(x: &'a crate::sdf::T) -> &'a u8 { 'l: loop {} }\n",
     [(1, "`crate::sdf`")]),
    ("mesh", "use crate::write_atomic;\npub(crate) fn f() { crate::mesh::g() }\n", []),
    ("spatial", "use crate::write_atomic;\nuse super::super::sdf;\nuse crate::nope;\n",
     [(1, "`crate::write_atomic`"), (2, "super::super"), (3, "unknown crate path")]),
    # Outside crates (the self-tests take `egui` and `candle_core` as dependencies).
    ("lessons", "use candle_core::DType;\nlet x = egui::Ui::new();\nuse rayon::prelude::*;\n",
     [(1, "crate `candle_core`"), (2, "crate `egui`")]),
    ("app", "use egui::Ui;\nfn f(x: candle_core::Tensor) {}\n// candle_core::DType\n",
     [(2, "crate `candle_core`")]),
    ("neural", "use candle_core::{DType, Tensor};\nlet d = my::egui::x;\n", []),
    ("cli", "crate::app::run(o);\nlet o = crate::app::GuiOptions {};\n"
            "crate::app::Viewport::new();\n", [(3, "only GuiOptions, TimelineAt, run, time_runs")]),
]
SELF_TEST_CRATES = frozenset({"egui", "candle_core", "rayon"})


def self_test():
    failures = 0
    for number, (module, snippet, expected, *top) in enumerate(SELF_TESTS, 1):
        _, found = check(module, snippet, bool(top and top[0]), SELF_TEST_CRATES)
        ok = len(found) == len(expected) and all(
            line == want_line and part in message
            for (line, message), (want_line, part) in zip(found, expected))
        if not ok:
            failures += 1
            print(f"self-test {number} failed: expected {expected}, found {found}")
    print(f"layers.py self-test: {len(SELF_TESTS) - failures}/{len(SELF_TESTS)} passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(self_test() if sys.argv[1:] == ["--self-test"] else main())
