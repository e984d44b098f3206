#!/usr/bin/env python3
"""Import cycles between the modules of each crate of the workspace.

A module's dependencies are the sibling modules it names through `crate::a::b`, `super::x`
or `self::` paths (in code, not comments). Prints every strongly connected component of
more than one module and exits 1 if there is one.

    python3 tools/module_cycles.py [REPO]
"""
import pathlib, re, sys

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

repo = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
crates = [repo / "src"] + sorted(p / "src" for p in (repo / "crates").iterdir() if (p / "src").is_dir())
found = False
for src in crates:
    mods = modules_of(src)
    graph = edges(mods)
    n_edges = sum(len(v) for v in graph.values())
    for comp in sccs(graph):
        found = True
        names = sorted("::".join(c) for c in comp)
        print(f"{src.parent.name or 'reflex-stance (FMU)'}: cycle between {', '.join(names)}")
        for a in comp:
            for b in graph[a]:
                if b in comp:
                    print(f"    {'::'.join(a)} -> {'::'.join(b)}")
    print(f"{src.parent.name or 'reflex-stance (FMU)'}: {len(mods)} modules, {n_edges} dependencies between them")
sys.exit(1 if found else 0)
