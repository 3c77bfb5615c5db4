"""C source text shared by the emitters."""


def c_string(s: str) -> str:
    """s as a C string literal (backslashes and double quotes escaped)."""
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'
