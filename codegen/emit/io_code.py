"""generated/<robot>/<robot>_io.h: CtlInput and CtlOutput from codegen/control/io_structs.py (the
signal layouts), and the macros that move them to and from the u and y vectors. Written by
`make generate` with the rest of the folder; its members are listed in the manifest ("structs")."""

from __future__ import annotations

from pathlib import Path

from codegen.control.io_structs import Member, structs
from codegen.control.layout import Layout


def _decl(m: Member) -> str:
    dims = "".join(f"[{macro or value}]" for macro, value in m.dims)
    return f"  {m.ctype} {m.name}{dims};"


def _comment(text: str, indent: str = "  ") -> list[str]:
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > 96:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}" if line else w
    lines.append(line)
    if len(lines) == 1:
        return [f"{indent}/* {lines[0]} */"]
    return [f"{indent}/* {lines[0]}"] + [f"{indent}   {x}" for x in lines[1:-1]] + [f"{indent}   {lines[-1]} */"]


def _struct(name: str, members: tuple[Member, ...]) -> list[str]:
    out = ["typedef struct {"]
    for m in members:
        if m.only_if:
            out.append(f"#ifdef {m.only_if}")
        out += _comment(m.doc)
        out.append(_decl(m))
        if m.only_if:
            out.append("#endif")
    return out + [f"}} {name};"]


def render(name: str, u: Layout, y: Layout, n: int, n_qp: int) -> str:
    s = structs(u, y, n, n_qp)
    up = name.upper()
    L = [
        f"/* {name}_io.h: the controller's input and output structs, generated from the signal layouts",
        " * (codegen/control/io_structs.py, signals.py). A block added to the input layout is a member",
        " * of CtlInput and packed by CTL_INPUT_TO_U without another edit. */",
        f"#ifndef {up}_IO_H",
        f"#define {up}_IO_H",
        "",
        "#include <string.h> /* memcpy, in the macros */",
        "",
        f'#include "{name}_config.h"',
        "",
        f"#define CTL_NQP {n_qp} /* the QPs, in the order of the qp_* members */",
    ]
    for m in s["CtlOutput"]:
        for macro, value in m.dims:
            if macro not in (None, "CTL_N", "CTL_NY", "CTL_NQP"):
                L.append(f"#define {macro} {value}")
    L += [""]
    L += _struct("CtlInput", s["CtlInput"]) + [""]
    L += _struct("CtlOutput", s["CtlOutput"]) + [""]
    # CtlInput -> u: every block of the input layout
    L.append("/* The input vector u (CTL_NU doubles) of a CtlInput: every member but t. */")
    lines = []
    for m in s["CtlInput"]:
        if m.name == "t":
            continue
        key = m.name.upper()
        if m.dims:
            lines.append(f"memcpy((u) + CTL_U_{key}, (in)->{m.name}, sizeof((in)->{m.name}))")
        else:
            lines.append(f"(u)[CTL_U_{key}] = (double)(in)->{m.name}")
    L += _macro("CTL_INPUT_TO_U(in, u)", lines)
    L.append("/* The named members of a CtlOutput from its y. */")
    lines = []
    for m in s["CtlOutput"]:
        if m.name in [b.name for b in y.blocks] and m.name != "y":
            key = m.name.upper()
            if m.dims:
                lines.append(f"memcpy((out)->{m.name}, (out)->y + CTL_Y_{key}, sizeof((out)->{m.name}))")
            elif m.ctype == "int":
                lines.append(f"(out)->{m.name} = (int)(out)->y[CTL_Y_{key}]")
            else:
                lines.append(f"(out)->{m.name} = (out)->y[CTL_Y_{key}]")
    L += _macro("CTL_OUTPUT_FROM_Y(out)", lines)
    L += [f"#endif /* {up}_IO_H */", ""]
    return "\n".join(L)


def _macro(head: str, statements: list[str]) -> list[str]:
    body = [f"    {st};" for st in statements]
    lines = [f"#define {head} \\", "  do { \\"] + [f"{b} \\" for b in body] + ["  } while (0)", ""]
    return lines


def generate(name: str, u: Layout, y: Layout, n: int, n_qp: int, folder: Path) -> list[Path]:
    path = folder / f"{name}_io.h"
    path.write_text(render(name, u, y, n, n_qp))
    return [path]
