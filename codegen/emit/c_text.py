"""C source text shared by the emitters."""


def c_string(s: str) -> str:
    """s as a C string literal (backslashes and double quotes escaped)."""
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_initialiser_macro(name: str, texts) -> list[str]:
    """`#define name { "a", "b", ... }` over several lines: an array initialiser of C strings."""
    return [f"#define {name} {{ \\", *(f"    {c_string(t)}, \\" for t in texts), "  }"]
