"""Models from SymPy expressions: the states and inputs as SymPy symbols, the model written as
text in the derive's language with each expression in Python's syntax, then compiled."""

import keyword

from ._cgmres import Model

_METHODS = ("dummy", "barrier", "relaxed", "penalty", "semismooth")
_RESERVED = {
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "t",
}


def bound(expr, *, lower=None, upper=None, **method):
    """An inequality lower ≤ expr ≤ upper (either side may be left out) for `from_sympy`, imposed
    by one method: `dummy=weight` (Ohtsuka's dummy input), `barrier=weight`, `relaxed=weight`
    (with `delta=...`), `penalty=weight` or `semismooth=epsilon`; none: the derive's default.
    Bounds and weights are numbers or SymPy expressions of the parameters."""
    unknown = set(method) - set(_METHODS) - {"delta"}
    if unknown:
        raise TypeError(f"bound() got unknown options {sorted(unknown)}; methods: {_METHODS}")
    return {"expr": expr, "lower": lower, "upper": upper, **method}


def _printer():
    from sympy.printing.str import StrPrinter

    class Printer(StrPrinter):
        """SymPy's `str()`, with every float printed exactly and Euler's number as exp(1)."""

        def _print_Float(self, e):
            return repr(float(e))

        def _print_Exp1(self, e):
            return "exp(1)"

    return Printer()


def _name(symbol, what):
    name = str(symbol)
    if not name.isidentifier() or keyword.iskeyword(name) or name in _RESERVED:
        raise ValueError(f"{what} `{name}` cannot be a name in a model (use another symbol name)")
    return name


def sympy_text(
    states,
    inputs,
    dynamics,
    stage_cost,
    terminal_cost=None,
    *,
    parameters=None,
    inequalities=(),
    equalities=(),
    terminal_equalities=(),
    name="Model",
):
    """The model text of a model given by SymPy expressions (see `from_sympy`)."""
    import sympy

    printer = _printer()

    def show(e):
        text = printer.doprint(sympy.sympify(e))
        return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'

    states = list(states)
    inputs = list(inputs)
    x_names = [_name(s, "state") for s in states]
    u_names = [_name(u, "input") for u in inputs]
    if isinstance(dynamics, dict):
        missing = [s for s in states if s not in dynamics]
        if missing:
            raise ValueError(f"no dynamics for states {missing}")
        dynamics = [dynamics[s] for s in states]
    dynamics = list(dynamics)
    if len(dynamics) != len(states):
        raise ValueError(f"{len(dynamics)} dynamics for {len(states)} states")
    parameters = dict(parameters or {})
    fields = []
    for p, value in parameters.items():
        p = _name(p, "parameter")
        try:
            n = len(value)
        except TypeError:
            fields.append(f"    {p}: f64,")
        else:
            fields.append(f"    {p}: [f64; {n}],")

    known = set(x_names) | set(u_names) | {str(p) for p in parameters} | {"t"}
    everything = [*dynamics, stage_cost]
    everything += [terminal_cost] if terminal_cost is not None else []
    for b in inequalities:
        everything += [v for k, v in b.items() if v is not None]
    everything += list(equalities) + list(terminal_equalities)
    undeclared = set()
    for e in everything:
        e = sympy.sympify(e)
        for s in e.atoms(sympy.Symbol, sympy.IndexedBase):
            label = str(s.label) if isinstance(s, sympy.IndexedBase) else str(s)
            if label not in known:
                undeclared.add(label)
    # An Indexed's base label and indices are atoms too; the base is known when declared.
    undeclared = {u for u in undeclared if not u.isdigit()}
    if undeclared:
        raise ValueError(
            f"symbols {sorted(undeclared)} are neither states, inputs nor parameters: "
            "give them in `parameters` (name → value, a list for an array)"
        )

    items = [f"dynamics({', '.join(f'{x} = {show(e)}' for x, e in zip(x_names, dynamics))})"]
    items.append(f"stage_cost = {show(stage_cost)}")
    if terminal_cost is not None:
        items.append(f"terminal_cost = {show(terminal_cost)}")
    for c in equalities:
        items.append(f"equality({show(c)})")
    for c in terminal_equalities:
        items.append(f"terminal_equality({show(c)})")
    for b in inequalities:
        options = [show(b["expr"])]
        for key in ("lower", "upper", *_METHODS, "delta"):
            if b.get(key) is not None:
                options.append(f"{key} = {show(b[key])}")
        items.append(f"inequality({', '.join(options)})")
    body = ",\n    ".join(items)
    return (
        f"#[ocp(states({', '.join(x_names)}), inputs({', '.join(u_names)}))]\n"
        f"#[ocp(\n    {body},\n)]\n"
        f"struct {name} {{\n" + "\n".join(fields) + ("\n" if fields else "") + "}\n"
    )


def from_sympy(states, inputs, dynamics, stage_cost, terminal_cost=None, *, backend="jit", **options):
    """A `Model` from SymPy expressions.

    `states` and `inputs` are SymPy symbols; `dynamics` the states' rates (a list in the
    states' order, or a dict symbol → expression); `stage_cost` L and `terminal_cost` φ
    expressions. Every other symbol is a parameter: `parameters` maps its name to its value (a
    list for an array, used in the expressions as `sympy.IndexedBase(name)[k]`), settable later
    by name. The symbol `t` is time. `inequalities` are `cgmres.bound(...)`s; `equalities` and
    `terminal_equalities` expressions equal to zero; `name` the model's name. The text it
    compiles (`sympy_text` with the same arguments) is `model.text`.
    """
    text = sympy_text(states, inputs, dynamics, stage_cost, terminal_cost, **options)
    return Model(text, backend=backend, parameters=dict(options.get("parameters") or {}))
