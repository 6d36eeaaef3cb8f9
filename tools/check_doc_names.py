#!/usr/bin/env python3
"""The Rust names the Markdown docs cite exist in the sources (docs that cannot drift).

Scans the Markdown files of the repository (every *.md outside target/, .venv/, .git/ and
tests/corpus/; or only the files given with --files) for code spans that are Rust paths,
`A::B`, `a::b::C`, `Type::method()`, `Type::method(args)`, `module::*`, and for `file.rs::name`
(a test in a file), and for the same paths written bare in ```text diagrams. Each path is checked
against an index of the workspace's Rust sources (*.rs outside target/, .venv/ and .git/):

* the last segment must be defined somewhere: fn, struct, enum, union, trait, type, const,
  static, mod, macro_rules!, an enum variant, a struct field, or a `pub use` re-export;
* `Type::item` (the segment before the last is a type): the type must be defined (or re-exported
  under that name), and the item must be one of its members: defined in an impl of the type, in
  its trait body (a trait), as its variant (an enum) or field (a struct), or a default method of
  a trait the type implements; type aliases (`type DamperHandler = Handler<DamperModel>`) are
  followed;
* `module::item` (the segment before the last is a module): the item must be defined, or
  re-exported, in a module whose path ends with the cited modules, the first of which may be a
  workspace crate (`vehicle_proc::metrics::stream`, `schemas::wire::ForceInput::applied`);
* `file.rs::name`: a file of that name holds the item.

Paths that start with an external crate (EXTERNAL_CRATES) are skipped; so are paths that start
with one of the external types or modules the docs cite unqualified (EXTERNAL_NAMES) when the
workspace does not define them. The parse of the Rust sources is lexical (comments, strings and
character literals removed, braces tracked), which is enough for this workspace's style.

Usage (from anywhere):
  python3 tools/check_doc_names.py                 # every Markdown file of the repository
  python3 tools/check_doc_names.py --files X.md    # only these files (e.g. a scratch file)
  python3 tools/check_doc_names.py -v              # also print every checked name
Exit status 0 when every cited name is defined, 1 when one is missing (each printed with
file:line), 2 on a usage error.
"""
import argparse
import re
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXCLUDED_DIRS = {"target", ".venv", ".git", "node_modules"}
EXCLUDED_PATHS = {("tests", "corpus")}

# External crates: a path starting with one of these is not checked.
EXTERNAL_CRATES = {
    # the standard library
    "std", "core", "alloc", "proc_macro",
    # the workspace's dependencies (Cargo.toml), and a few more commonly named
    "anyhow", "approx", "cc", "clap", "criterion", "ctrlc", "iceoryx2", "indicatif", "itoa",
    "libc", "libloading", "linux_futex", "mcap", "memmap2", "nalgebra", "nix", "plotters", "rand",
    "rand_chacha", "roxmltree", "rustfft", "schemars", "serde", "serde_json", "statrs",
    "tempfile", "thiserror", "tokio", "toml", "zerocopy", "zip", "zmij", "jsonschema",
    # primitive types
    "bool", "char", "str", "u8", "u16", "u32", "u64", "u128", "usize", "i8", "i16", "i32", "i64",
    "i128", "isize", "f32", "f64",
}

# External types and modules the docs cite without their crate (profiles, library behaviour). A
# path starting with one of these is checked against the workspace first and skipped only when
# the workspace does not define it.
EXTERNAL_NAMES = {
    # std
    "array", "fs", "io", "mem", "ptr", "thread", "process", "env", "iter", "fmt", "sync",
    "Rc", "Arc", "Box", "Vec", "String", "Option", "Result", "File", "Path", "PathBuf",
    "Duration", "Instant", "HashMap", "BTreeMap", "Mutex",
    # iceoryx2 (and its building blocks)
    "ipc", "posix_shared_memory", "Node", "NodeBuilder", "NodeState", "ProcessGuard",
    "ProcessState", "MemoryMappingCreationError", "PortFactory", "SignalHandlingMode",
    "SharedMemory", "Receiver", "Sender", "Chunk", "FileName",
    # iceoryx2 type names of the wire messages (`type_name("yawdamp::DamperCommand")`), not paths
    "yawdamp",
    # mcap
    "Writer",
}

# Methods every type may have through derives or std traits.
STD_TRAIT_METHODS = {
    "default", "clone", "eq", "ne", "fmt", "hash", "cmp", "partial_cmp", "from", "into",
    "try_from", "try_into", "to_string", "to_owned", "drop", "deref", "as_ref", "serialize",
    "deserialize", "json_schema", "from_str", "into_iter", "next",
}

# Names a document cites on purpose although the code no longer has them (what was tried and
# reverted): (Markdown file, cited path) -> why. Keep it short: a stale name is fixed in the doc.
HISTORICAL = {
    ("BENCHMARKS.md", "Observer::idle"): "the hook of the reverted experiment, commit 01df0bf",
}

# The owner of the items a macro_rules! body defines (methods of the types it is invoked for).
MACRO = "<macro_rules!>"

TYPE_KINDS = {"struct", "enum", "union", "trait", "alias"}
IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
PATH = rf"{IDENT}(?:::{IDENT})+"


# ---------------------------------------------------------------------------------------------
# Rust sources


def strip_rust(text):
    """`text` with comments, string and character literals blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)

    def blank(s):
        return re.sub(r"[^\n]", " ", s)

    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(blank(text[i:j]))
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(blank(text[i:j]))
            i = j
        elif (m := re.compile(r'b?r(#*)"').match(text, i)) and (i == 0 or not re.match(r"\w", text[i - 1])):
            end = text.find('"' + m.group(1), m.end())
            j = n if end < 0 else end + 1 + len(m.group(1))
            out.append('""' + blank(text[i + 2 : j]))
            i = j
        elif c == '"' or (c == "b" and text.startswith('b"', i) and (i == 0 or not re.match(r"\w", text[i - 1]))):
            j = i + (2 if c == "b" else 1)
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append('""' + blank(text[i + 2 : j]))
            i = j
        elif c == "'" or (c == "b" and text.startswith("b'", i) and (i == 0 or not re.match(r"\w", text[i - 1]))):
            k = i + (1 if c == "b" else 0)
            m = re.compile(r"'(?:\\(?:x[0-9a-fA-F]{2}|u\{[0-9a-fA-F]+\}|.)|[^\\'\n])'").match(text, k)
            if m:  # a character literal
                out.append(" " * (m.end() - i))
                i = m.end()
            else:  # a lifetime or a label: blanked with its name (`'static` is no item)
                m = re.compile(rf"'{IDENT}").match(text, i)
                j = m.end() if m else i + 1
                out.append(" " * (j - i))
                i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


TOKEN = re.compile(rf"{IDENT}|\d[0-9A-Za-z_]*(?:\.[0-9][0-9A-Za-z_]*)?|::|->|=>|\S")


class Def:
    __slots__ = ("name", "kind", "file", "line", "roots", "mods", "owner", "target")

    def __init__(self, name, kind, file, line, roots, mods, owner=None, target=None):
        self.name, self.kind, self.file, self.line = name, kind, file, line
        self.roots, self.mods, self.owner, self.target = roots, mods, owner, target

    def in_module(self, chain):
        """The module path of this item ends with `chain` (its first module may be the crate)."""
        if not chain:
            return True
        for root in self.roots:
            full = (root,) + self.mods
            if len(chain) <= len(full) and full[len(full) - len(chain):] == tuple(chain):
                return True
        return False


class Frame:
    __slots__ = ("kind", "name", "paren", "bracket", "expect")

    def __init__(self, kind, name, paren, bracket):
        self.kind, self.name, self.paren, self.bracket = kind, name, paren, bracket
        self.expect = True  # an enum variant may start here


def base_name(tokens):
    """The type a token list names: the last identifier before generics (`a::B<T>` -> `B`)."""
    depth, last = 0, None
    for t in tokens:
        if t == "<":
            depth += 1
        elif t == ">":
            depth -= 1
        elif depth == 0 and re.fullmatch(IDENT, t) and t not in ("dyn", "mut", "const", "unsafe"):
            last = t
        if depth == 0 and last and t == "<":
            break
    return last


class Index:
    def __init__(self):
        self.defs = defaultdict(list)
        self.aliases = defaultdict(set)  # type alias or `use … as` name -> names it stands for
        self.impls = defaultdict(set)  # type -> traits it implements
        self.files = defaultdict(list)  # file name (`faults.rs`) -> paths
        self.file_defs = defaultdict(set)  # path -> names defined in it

    def add(self, d):
        self.defs[d.name].append(d)
        self.file_defs[d.file].add(d.name)

    def names_of_type(self, t):
        """`t` and every name it stands for through aliases and re-exports, transitively."""
        seen, todo = set(), [t]
        while todo:
            x = todo.pop()
            if x in seen:
                continue
            seen.add(x)
            todo.extend(self.aliases.get(x, ()))
        return seen


def package_of(path):
    """The package directory of a .rs file and its crate names (package, lib, directory)."""
    for d in path.parents:
        toml = d / "Cargo.toml"
        text = toml.read_text(encoding="utf-8", errors="replace") if toml.is_file() else ""
        if "[package]" in text:
            names = {d.name.replace("-", "_")}
            section = None
            for line in text.splitlines():
                s = line.strip()
                if s.startswith("["):
                    section = s
                m = re.match(r'name\s*=\s*"([^"]+)"', s)
                if m and section in ("[package]", "[lib]"):
                    names.add(m.group(1).replace("-", "_"))
            return d, names
        if d == ROOT:
            break
    return None, set()


def module_of(path):
    """The crate names and the module path of a .rs file."""
    pkg, names = package_of(path)
    if pkg is None:
        return {path.stem}, ()
    rel = path.relative_to(pkg).parts
    if rel[0] == "src" and len(rel) >= 3 and rel[1] == "bin":
        rel = rel[2:]
        target = rel[0][:-3] if len(rel) == 1 else rel[0]
        rel = rel[1:] if len(rel) > 1 else ()
    elif rel[0] == "src":
        rel, target = rel[1:], None
    elif rel[0] in ("tests", "benches", "examples") and len(rel) >= 2:
        target = rel[1][:-3] if len(rel) == 2 else rel[1]
        rel = rel[2:] if len(rel) > 2 else ()
    else:  # build.rs
        rel, target = (), path.stem
    roots = set(names) | ({target.replace("-", "_")} if target else set())
    mods = list(rel)
    if mods:
        last = mods[-1][:-3] if mods[-1].endswith(".rs") else mods[-1]
        mods[-1] = last
        if last in ("lib", "main", "mod"):
            mods.pop()
    return frozenset(roots), tuple(mods)


def index_file(idx, path):
    rel = str(path.relative_to(ROOT))
    idx.files[path.name].append(rel)
    roots, file_mods = module_of(path)
    text = strip_rust(path.read_text(encoding="utf-8", errors="replace"))
    toks, lines = [], []
    line, pos = 1, 0
    for m in TOKEN.finditer(text):
        line += text.count("\n", pos, m.start())
        pos = m.start()
        toks.append(m.group())
        lines.append(line)

    stack = []
    paren = bracket = 0
    pending = None  # (kind, name) of the item whose `{` comes next
    prev = None

    def mods():
        return file_mods + tuple(f.name for f in stack if f.kind == "mod")

    def in_macro():
        return any(f.kind == "macro" for f in stack)

    def owner():
        if stack and stack[-1].kind in ("impl", "trait"):
            return stack[-1].name
        return None

    def define(name, kind, i, own=None, target=None):
        if not name:
            return
        if in_macro():  # generated by a macro of this file for types of this file
            if kind in ("fn", "const"):
                idx.add(Def(name, kind, rel, lines[i], roots, mods(), MACRO, target))
            return
        idx.add(Def(name, kind, rel, lines[i], roots, mods(), own, target))

    n = len(toks)
    i = 0
    while i < n:
        t = toks[i]
        nxt = toks[i + 1] if i + 1 < n else None
        top = stack[-1] if stack else None
        at_base = top is not None and paren == top.paren and bracket == top.bracket
        if t == "(":
            paren += 1
        elif t == ")":
            paren -= 1
        elif t == "[":
            bracket += 1
        elif t == "]":
            bracket -= 1
        elif t == "{":
            if pending:
                kind, name = pending
            elif top is not None and top.kind == "enum" and at_base:
                kind, name = "variant", top.name  # `Variant { field: T }`
            else:
                kind, name = "block", None
            stack.append(Frame(kind, name, paren, bracket))
            pending = None
        elif t == "}":
            if stack:
                stack.pop()
            if stack and stack[-1].kind == "enum":
                stack[-1].expect = False
        elif t == ";":
            if pending and (paren, bracket) == ((top.paren, top.bracket) if top else (0, 0)):
                pending = None
        elif t == "," and top is not None and top.kind == "enum" and at_base:
            top.expect = True
        elif top is not None and top.kind == "enum" and at_base and top.expect and re.fullmatch(IDENT, t):
            define(t, "variant", i, top.name)
            top.expect = False
        elif top is not None and top.kind in ("struct", "variant") and at_base and nxt == ":" and re.fullmatch(IDENT, t) and t != "pub":
            define(t, "field", i, top.name)
        elif t in ("fn", "struct", "enum", "union", "trait", "mod", "static") and nxt and re.fullmatch(IDENT, nxt):
            if t == "union" and not (toks[i + 2:i + 3] in (["{"], ["<"])):
                pass  # `union` is a contextual keyword
            else:
                kind = {"fn": "fn", "mod": "mod"}.get(t, t)
                define(nxt, kind, i + 1, owner() if t == "fn" else None)
                if t in ("struct", "enum", "union", "trait", "mod", "fn"):
                    pending = ({"union": "struct"}.get(t, t), nxt)
                i += 1
        elif t == "const" and nxt and re.fullmatch(IDENT, nxt) and nxt not in ("fn", "unsafe", "extern", "_"):
            define(nxt, "const", i + 1, owner())
            i += 1
        elif t == "type" and nxt and re.fullmatch(IDENT, nxt):
            own = owner()
            define(nxt, "alias" if own is None else "type", i + 1, own)
            if own is None:  # `type A<T> = B<T>;`
                j = i + 2
                while j < n and toks[j] != "=" and toks[j] != ";":
                    j += 1
                k = j + 1
                while k < n and toks[k] != ";":
                    k += 1
                target = base_name(toks[j + 1:k]) if j < n and toks[j] == "=" else None
                if target:
                    idx.aliases[nxt].add(target)
            i += 1
        elif t == "macro_rules" and nxt == "!" and i + 2 < n:
            define(toks[i + 2], "macro", i + 2)
            pending = ("macro", toks[i + 2])
            i += 2
        elif t == "impl" and prev in (None, "{", "}", ";", "]", "unsafe", "default"):
            j, depth = i + 1, 0
            if j < n and toks[j] == "<":  # the impl's generics
                while j < n:
                    depth += {"<": 1, ">": -1}.get(toks[j], 0)
                    j += 1
                    if depth == 0:
                        break
            head = []
            while j < n and toks[j] not in ("{", ";", "where"):
                head.append(toks[j])
                j += 1
            d, split = 0, None
            for k, x in enumerate(head):
                d += {"<": 1, ">": -1}.get(x, 0)
                if x == "for" and d == 0:
                    split = k
                    break
            if split is None:
                trait, self_ty = None, base_name(head)
            else:
                trait, self_ty = base_name(head[:split]), base_name(head[split + 1:])
            if self_ty and trait:
                idx.impls[self_ty].add(trait)
            pending = ("impl", self_ty)
        elif t == "use" and prev in ("pub", ")"):
            # `pub use a::b::{C, D as E};`: C and E are names of this module.
            j = i + 1
            tree = []
            while j < n and toks[j] != ";":
                tree.append(toks[j])
                j += 1
            for k, x in enumerate(tree):
                if not re.fullmatch(IDENT, x) or x in ("as", "self", "crate", "super"):
                    continue
                after = tree[k + 1] if k + 1 < len(tree) else None
                if after == "::":
                    continue
                if after == "as" and k + 2 < len(tree):
                    define(tree[k + 2], "use", i, None, x)
                    idx.aliases[tree[k + 2]].add(x)
                elif k > 0 and tree[k - 1] == "as":
                    continue
                else:
                    define(x, "use", i, None, x)
            i = j
            prev = ";"
            i += 1
            continue
        prev = t
        i += 1


def build_index():
    idx = Index()
    for path in sorted(ROOT.rglob("*.rs")):
        parts = path.relative_to(ROOT).parts
        if EXCLUDED_DIRS.intersection(parts):
            continue
        index_file(idx, path)
    return idx


# ---------------------------------------------------------------------------------------------
# Resolution


def is_type(seg):
    return seg[:1].isupper() and not re.fullmatch(r"[A-Z0-9_]{2,}", seg)


def resolve(idx, segs):
    """None when the path resolves, else why not. 'external' when it is not the workspace's."""
    while segs and segs[0] in ("crate", "self", "super"):
        segs = segs[1:]
    if len(segs) < 2:
        return None if segs and idx.defs.get(segs[0]) else "not defined"
    if segs[0] in EXTERNAL_CRATES:
        return "external"
    why = resolve_in_workspace(idx, segs)
    if why and segs[0] in EXTERNAL_NAMES:
        return "external"
    return why


def resolve_in_workspace(idx, segs):
    last = segs[-1]
    defs = idx.defs.get(last, [])
    if not defs and last not in STD_TRAIT_METHODS:
        return f"`{last}` is defined nowhere in the Rust sources"
    owner = segs[-2]
    if is_type(owner):
        chain = segs[:-2]
        if any(is_type(s) for s in chain):  # `Enum::Variant::field`: the variant's fields
            chain = []
        types = [
            d
            for d in idx.defs.get(owner, [])
            if (d.kind in TYPE_KINDS or d.kind == "use") and d.in_module(chain)
        ]
        if not types and len(segs) >= 3:  # `Enum::Variant::field`: a field of the variant
            types = [
                Def(d.owner, "enum", d.file, d.line, d.roots, d.mods)
                for d in idx.defs.get(owner, [])
                if d.kind == "variant" and d.owner == segs[-3]
            ]
        if not types:
            where = f" in `{'::'.join(chain)}`" if chain else ""
            if idx.defs.get(owner) and chain:
                return f"type `{owner}` is not defined{where} (it is in {places(idx.defs[owner])})"
            return f"type `{owner}` is defined nowhere{where}"
        names = set()
        for d in types:
            names |= idx.names_of_type(d.target or d.name)
        names |= idx.names_of_type(owner)
        traits = set()
        for x in names:
            traits |= idx.impls.get(x, set())
        type_files = {d.file for d in types if d.kind != "use"}
        type_files |= {d.file for x in names for d in idx.defs.get(x, []) if d.kind in TYPE_KINDS}
        for d in defs:
            if d.owner in names or (d.owner in traits and d.kind in ("fn", "const", "type")):
                return None
            if d.owner == MACRO and d.file in type_files:
                return None
        if last in STD_TRAIT_METHODS:
            return None
        return f"`{owner}` has no member `{last}`"
    chain = segs[:-1]
    if any(is_type(s) for s in chain):
        return None if defs else f"`{last}` is defined nowhere"
    for d in defs:
        if d.owner is None and d.kind not in ("field", "variant") and d.in_module(chain):
            return None
    items = [d for d in defs if d.owner is None]
    if not items:
        owners = sorted({d.owner for d in defs if d.owner})
        return f"`{last}` is not a module item (it is a member of {', '.join(owners)})"
    return f"`{last}` is not in a module `{'::'.join(chain)}` (it is in {places(items)})"


def places(defs, at_most=4):
    """Where the definitions are, as file:line."""
    shown = sorted({f"{d.file}:{d.line}" for d in defs})
    more = f" and {len(shown) - at_most} more" if len(shown) > at_most else ""
    return ", ".join(shown[:at_most]) + more


def resolve_file_item(idx, fname, segs):
    paths = [p for ps in idx.files.values() for p in ps if p == fname or p.endswith("/" + fname)]
    if not paths:
        return f"no file `{fname}` in the Rust sources"
    last = segs[-1]
    for p in paths:
        if last in idx.file_defs.get(p, set()):
            return None
    return f"`{last}` is not defined in {', '.join(paths)}"


# ---------------------------------------------------------------------------------------------
# Markdown


FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})([^\n]*)\n(.*?)^ {0,3}\1[ \t]*$", re.M | re.S)
SPAN = re.compile(r"(?<!`)(`+)(?!`)((?:[^`\n]|\n(?![ \t]*\n)|`(?!\1))+?)(?<!`)\1(?!`)")
BARE_PATH = re.compile(rf"(?<![\w:]){PATH}(?![\w:])")


def cited_names(text):
    """(line, kind, name) of every checked citation: kind 'path' or 'file'."""
    out = []
    fences = []
    for m in FENCE.finditer(text):
        fences.append((m.start(), m.end()))
        info = m.group(2).strip().split()
        if not info or info[0] == "text":
            for p in BARE_PATH.finditer(m.group(3)):
                out.append((text.count("\n", 0, m.start(3) + p.start()) + 1, "path", p.group()))
    # Code spans outside the fences.
    masked = list(text)
    for a, b in fences:
        for k in range(a, b):
            if masked[k] != "\n":
                masked[k] = " "
    masked = "".join(masked)
    for m in SPAN.finditer(masked):
        c = " ".join(m.group(2).split())
        line = masked.count("\n", 0, m.start()) + 1
        if "…" in c:
            continue  # an elided name
        if p := re.fullmatch(rf"({PATH})(?:::\*)?(?:\(.*\))?", c):
            out.append((line, "path", p.group(1)))
        elif p := re.fullmatch(rf"([\w./-]+\.rs)::({IDENT}(?:::{IDENT})*)(?:\(\))?", c):
            out.append((line, "file", f"{p.group(1)}::{p.group(2)}"))
    return sorted(out)


def markdown_files():
    files = []
    for path in sorted(ROOT.rglob("*.md")):
        parts = path.relative_to(ROOT).parts
        if EXCLUDED_DIRS.intersection(parts):
            continue
        if any(parts[: len(x)] == x for x in EXCLUDED_PATHS):
            continue
        files.append(path)
    return files


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--files", nargs="+", type=Path, help="check only these Markdown files")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every checked name")
    args = ap.parse_args()
    files = args.files if args.files else markdown_files()
    for f in files:
        if not f.is_file():
            print(f"check_doc_names: no such file: {f}", file=sys.stderr)
            return 2
    idx = build_index()
    checked, external, historical, missing, distinct = 0, 0, 0, [], set()
    for f in files:
        shown = f.resolve()
        shown = shown.relative_to(ROOT) if shown.is_relative_to(ROOT) else f
        for line, kind, name in cited_names(f.read_text(encoding="utf-8")):
            if (f.name, name) in HISTORICAL:
                historical += 1
                if args.verbose:
                    print(f"{shown}:{line}: {name}: historical, skipped ({HISTORICAL[f.name, name]})")
                continue
            if kind == "file":
                fname, _, rest = name.partition(".rs::")
                why = resolve_file_item(idx, fname + ".rs", rest.split("::"))
            else:
                why = resolve(idx, name.split("::"))
            if why == "external":
                external += 1
                if args.verbose:
                    print(f"{shown}:{line}: {name}: external, skipped")
                continue
            checked += 1
            distinct.add(name)
            if why:
                missing.append(f"{shown}:{line}: `{name}`: {why}")
            elif args.verbose:
                print(f"{shown}:{line}: {name}: ok")
    for m in missing:
        print(m)
    files_word = "file" if len(files) == 1 else "files"
    verdict = f"{len(missing)} missing" if missing else "all defined in the Rust sources"
    print(
        f"check_doc_names: {checked} cited Rust names ({len(distinct)} distinct) in {len(files)} "
        f"Markdown {files_word}: {verdict} ({external} external and {historical} historical "
        f"not checked)"
    )
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
