#!/usr/bin/env python3
"""Import cycles between the modules of each crate of the workspace, and of the Python
package and the Python tests.

Rust: a module's dependencies are the sibling modules it names through `crate::a::b`,
`super::x` or `self::` paths (in code, not comments).
Python (python/reflexstance, tests/python): every `import` and `from ... import` anywhere
in a module, including those inside functions (an import deferred to call time is still a
dependency, and two modules that defer their imports of each other are still a circle);
relative imports are resolved against the package, a name imported from the package itself
counts as a dependency on its `__init__` only where `__init__` defines it.
Prints every strongly connected component of more than one module and exits 1 if there is one.

    python3 tools/module_cycles.py [REPO]
"""
import ast, pathlib, re, sys

def modules_of(src: pathlib.Path):
    """Map module path (tuple) -> source text, for a crate's src/ directory."""
    out = {}
    for f in sorted(src.rglob("*.rs")):
        rel = f.relative_to(src).with_suffix("")
        parts = list(rel.parts)
        if parts[0] == "bin":
            continue
        if parts[-1] in ("lib", "mod", "main"):
            parts = parts[:-1]
        text = "\n".join(line.split("//")[0] for line in f.read_text().splitlines())
        # tests inside a module may reach anywhere: leave #[cfg(test)] modules out
        cut = text.find("#[cfg(test)]")
        if cut >= 0:
            text = text[:cut]
        out[tuple(parts)] = text
    return out

def edges(mods):
    names = set(mods)
    graph = {m: set() for m in mods}
    for m, text in mods.items():
        for path in re.findall(r"\b((?:crate|super|self)(?:::[A-Za-z_][A-Za-z0-9_]*)+)", text):
            segs = path.split("::")
            if segs[0] == "crate":
                base, rest = [], segs[1:]
            else:
                base = list(m)
                rest = segs
                while rest and rest[0] in ("super", "self"):
                    if rest[0] == "super":
                        base = base[:-1]
                    rest = rest[1:]
            target = tuple(base)
            for s in rest:
                if target + (s,) in names:
                    target = target + (s,)
                else:
                    break
            # depend on the deepest named module; a module's own ancestors and descendants
            # (re-exports, mod declarations) are not edges between siblings
            if target and target != m and target[:len(m)] != m and m[:len(target)] != target:
                graph[m].add(target)
    return graph

def sccs(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(10000)
    def visit(v):
        index[v] = low[v] = counter[0]; counter[0] += 1; stack.append(v); on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w); low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop(); on.discard(w); comp.append(w)
                if w == v: break
            out.append(comp)
    for v in graph:
        if v not in index:
            visit(v)
    return [c for c in out if len(c) > 1]

def python_modules(root: pathlib.Path, package: str | None):
    """Map dotted module name -> parsed tree for the .py files under `root` (a package named
    `package`, or a flat folder of top-level modules when None)."""
    out = {}
    for f in sorted(root.rglob("*.py")):
        rel = f.relative_to(root).with_suffix("")
        if any(part.startswith(".") or part == "__pycache__" for part in rel.parts):
            continue
        if package is not None and not (f.parent / "__init__.py").is_file():
            continue  # not part of the package (e.g. sources built into FMUs)
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        name = ".".join(([package] if package else []) + parts)
        out[name] = (ast.parse(f.read_text(), str(f)), f.name == "__init__.py")
    return out

def python_edges(mods):
    graph = {m: set() for m in mods}
    defined = {}  # package -> names its __init__ binds at top level
    for m, (tree, is_init) in mods.items():
        if is_init:
            names = set()
            for node in tree.body:
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    names |= {(a.asname or a.name).split(".")[0] for a in node.names}
                elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                    names.add(node.name)
                elif isinstance(node, ast.Assign):
                    names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
            defined[m] = names
    for m, (tree, is_init) in mods.items():
        package = m if is_init else m.rpartition(".")[0]
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".") if package else []
                    base = base[:len(base) - (node.level - 1)]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                for a in node.names:
                    sub = f"{source}.{a.name}" if source else a.name
                    if sub in mods:
                        targets.append(sub)
                    elif source in mods and (source not in defined or a.name in defined[source]):
                        targets.append(source)
            for target in targets:
                while target and target not in mods:
                    target = target.rpartition(".")[0]
                if target and target != m:
                    graph[m].add(target)
    return graph

def report(label, mods, graph, join):
    found = False
    for comp in sccs(graph):
        found = True
        names = sorted(join(c) for c in comp)
        print(f"{label}: cycle between {', '.join(names)}")
        for a in comp:
            for b in sorted(graph[a]):
                if b in comp:
                    print(f"    {join(a)} -> {join(b)}")
    print(f"{label}: {len(mods)} modules, {sum(len(v) for v in graph.values())} dependencies between them")
    return found

repo = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
crates = [repo / "src"] + sorted(p / "src" for p in (repo / "crates").iterdir() if (p / "src").is_dir())
found = False
for src in crates:
    mods = modules_of(src)
    found |= report(src.parent.name or "reflex-stance (FMU)", mods, edges(mods), "::".join)
for root, package in ((repo / "python" / "reflexstance", "reflexstance"), (repo / "tests" / "python", None)):
    if root.is_dir():
        mods = python_modules(root, package)
        found |= report(f"{root.relative_to(repo)} (Python)", mods, python_edges(mods), str)
sys.exit(1 if found else 0)
