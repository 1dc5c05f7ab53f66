"""A small typed intermediate representation of a CasADi SX function, and the passes the C printer runs.

:func:`from_casadi` reads a function's instruction list (``Function.instruction_*``) into a
:class:`Program`: one :class:`Instruction` per CasADi operation, in CasADi's evaluation order, with
its operands as instruction indices (not CasADi's reused work-vector slots), and one :class:`Store`
per output nonzero.  The passes are plain functions of a program:

* :func:`eliminate_common_subexpressions` -- an operation on the same operands as an earlier one
  is the earlier one (IEEE arithmetic is deterministic: equal operation on equal operands gives
  equal bits, so the printed C stays bit-identical to CasADi's evaluator);
* :func:`find_loops` -- multiply-accumulate chains over a contiguous array (the Grunwald-Letnikov
  dot products) grouped into loops (:class:`LoopGroup`), and :func:`fuse_loops`;
* :func:`call_cones` -- library calls and their operand cones, scheduled first.

Nothing here knows C: emission is :mod:`smcgen.codegen.c_printer`.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field, replace
from typing import Iterable, Sequence

import casadi as ca

OP_NAMES = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}
"""CasADi operation code -> its name without ``OP_`` in lower case (``ca.OP_ADD`` -> ``"add"``)."""

LEAVES = (ca.OP_INPUT, ca.OP_CONST)


@dataclass(frozen=True)
class Instruction:
    """One CasADi operation.

    Attributes
    ----------
    index : int
        Position in CasADi's evaluation order.
    op : int
        CasADi operation code (``casadi.OP_*``).
    args : tuple of int
        Operand instructions (indices), in CasADi's operand order; empty for leaves.
    input : tuple of (int, int) or None
        ``(input, nonzero)`` of an ``OP_INPUT``.
    value : float or None
        The number of an ``OP_CONST``.
    """

    index: int
    op: int
    args: tuple[int, ...] = ()
    input: tuple[int, int] | None = None
    value: float | None = None

    @property
    def name(self) -> str:
        """The operation's name (``"add"``, ``"if_else_zero"``, ...)."""
        return OP_NAMES.get(self.op, str(self.op))

    @property
    def is_leaf(self) -> bool:
        """An input read or a constant (no arithmetic)."""
        return self.op in LEAVES


@dataclass(frozen=True)
class Store:
    """Output nonzero ``nonzero`` of output ``output`` takes the value of instruction ``source``."""

    output: int
    nonzero: int
    source: int


@dataclass
class Program:
    """The operations of one SX function in CasADi's order and the stores of its outputs.

    Attributes
    ----------
    name : str
        The function's name.
    instructions : list of Instruction
        ``instructions[k].index == k``.
    stores : list of Store
        One per output nonzero, in CasADi's order.
    n_in, n_out : int
        Number of inputs and outputs of the function.
    same : dict
        ``{instruction: earlier equal instruction}`` found by :func:`eliminate_common_subexpressions`.
    """

    name: str
    instructions: list[Instruction]
    stores: list[Store]
    n_in: int
    n_out: int
    same: dict[int, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.instructions)

    def __getitem__(self, k: int) -> Instruction:
        return self.instructions[k]

    def users(self) -> list[list[int]]:
        """``users[k]``: the instructions using ``k`` as an operand, and ``-1`` once per store of ``k``."""
        out: list[list[int]] = [[] for _ in self.instructions]
        for ins in self.instructions:
            for a in ins.args:
                out[a].append(ins.index)
        for s in self.stores:
            out[s.source].append(-1)
        return out


def from_casadi(f: ca.Function) -> Program:
    """The :class:`Program` of an SX function (CasADi's instruction list, operands resolved).

    Parameters
    ----------
    f : casadi.Function
        An ``SXFunction``.

    Returns
    -------
    Program
        Instructions in CasADi's order; output instructions become :class:`Store` entries.
    """
    cur: dict[int, int] = {}  # work-vector slot -> instruction whose value it holds
    instructions: list[Instruction] = []
    stores: list[Store] = []
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        outs = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            stores.append(Store(outs[0], outs[1], cur[ins[0]]))
            instructions.append(Instruction(k, op))  # a placeholder keeps index == position
            continue
        if op == ca.OP_INPUT:
            instructions.append(Instruction(k, op, input=(ins[0], ins[1])))
        elif op == ca.OP_CONST:
            instructions.append(Instruction(k, op, value=float(f.instruction_constant(k))))
        else:
            instructions.append(Instruction(k, op, tuple(cur[i] for i in ins if i >= 0)))
        cur[outs[0]] = k
    return Program(f.name(), instructions, stores, f.n_in(), f.n_out())


def _key(ins: Instruction) -> tuple:
    if ins.op == ca.OP_CONST:
        return ("const", struct.pack("<d", ins.value))  # the bits: 0.0 and -0.0 differ
    if ins.op == ca.OP_INPUT:
        return ("input",) + ins.input
    return (ins.op,) + ins.args


def eliminate_common_subexpressions(prog: Program) -> Program:
    """The program with every repeated operation replaced by its first occurrence.

    Two instructions are the same when they have the same operation on the same operands in the same
    order (after the operands themselves were merged), or are the same input nonzero, or the same
    constant bit for bit.  Commutativity is not used: ``a + b`` and ``b + a`` stay two operations
    (their NaN payloads may differ), so the result is CasADi's, bit for bit.

    Parameters
    ----------
    prog : Program
        Usually straight from :func:`from_casadi`.

    Returns
    -------
    Program
        Operands and stores rewritten to the first occurrences; :attr:`Program.same` maps each
        dropped instruction to the one that replaces it.
    """
    rep: dict[int, int] = {}
    seen: dict[tuple, int] = {}
    out: list[Instruction] = []
    for ins in prog.instructions:
        if ins.op == ca.OP_OUTPUT:
            out.append(ins)
            continue
        ins = replace(ins, args=tuple(rep.get(a, a) for a in ins.args)) if ins.args else ins
        key = _key(ins)
        if key in seen:
            rep[ins.index] = seen[key]
        else:
            seen[key] = ins.index
        out.append(ins)
    stores = [replace(s, source=rep.get(s.source, s.source)) for s in prog.stores]
    return Program(prog.name, out, stores, prog.n_in, prog.n_out, {**prog.same, **rep})



def parameter_only(prog: Program, inp: int) -> list[bool]:
    """``pure[k]``: operation ``k`` depends on input ``inp`` and constants only, and on ``inp``.

    With ``inp`` the parameters, these are the values a step could compute once per parameter set
    (the prepared parameters); input reads and constants themselves are never ``pure``.

    Parameters
    ----------
    prog : Program
        The program.
    inp : int
        The input index (the parameters).
    """
    param = [False] * len(prog)  # depends on inp (and constants) only, leaves included
    const = [False] * len(prog)
    pure = [False] * len(prog)
    for ins in prog.instructions:
        k = ins.index
        if ins.op == ca.OP_INPUT:
            param[k] = ins.input[0] == inp
        elif ins.op == ca.OP_CONST:
            const[k] = True
        elif ins.op != ca.OP_OUTPUT and ins.args and all(param[a] or const[a] for a in ins.args) \
                and any(param[a] for a in ins.args):
            param[k] = pure[k] = True
    return pure


# --- multiply-accumulate loops ------------------------------------------------------------------

@dataclass(frozen=True)
class ArrayView:
    """Input nonzeros ``first .. first + length - 1`` of one input are the C array ``pointer[0 .. length-1]``."""

    input: int
    first: int
    length: int
    pointer: str


@dataclass
class Chain:
    """``acc_k = acc_(k-1) + c_k * x[e_k]``: one multiply-accumulate chain over an :class:`ArrayView`.

    Attributes
    ----------
    steps : list of int
        The ADD instructions, in order; ``steps[0]``'s first operand is the chain's seed.
    view : ArrayView
        The array the elements ``x[e_k]`` belong to.
    elems : list of int
        ``e_k``, input nonzeros.
    consts : list of float
        ``c_k``.
    terms : list of int
        The MUL instructions ``c_k * x[e_k]``.
    """

    steps: list[int]
    view: ArrayView
    elems: list[int]
    consts: list[float]
    terms: list[int]

    @property
    def stride(self) -> int:
        return self.elems[1] - self.elems[0]


@dataclass
class LoopGroup:
    """Chains with one stride and consecutive starts (interleaved partial sums), ``trips`` steps each.

    ``anchor`` is the instruction where the loop may be printed (the last chain's first step).
    """

    anchor: int
    chains: list[Chain]
    trips: int

    def seeds(self, prog: Program) -> list[int]:
        """The instruction each accumulator starts from.

        Parameters
        ----------
        prog : Program
            The program the group was found in.
        """
        return [prog[c.steps[0]].args[0] for c in self.chains]

    def results(self) -> list[int]:
        """The last step of each chain inside the loop: its value leaves the loop."""
        return [c.steps[self.trips - 1] for c in self.chains]


MIN_LOOP = 8  # shorter multiply-accumulate chains stay straight-line code
MAX_ACCUMULATORS = 4  # accumulators of one fused loop (wider fusions measured slower: not vectorised)


def find_loops(prog: Program, arrays: Sequence[ArrayView], min_loop: int = MIN_LOOP) -> list[LoopGroup]:
    """Multiply-accumulate chains over the contiguous ``arrays``, grouped into loops.

    A chain is a run of ``acc = acc + c * x[e]`` whose product is used once, whose constant ``c`` is
    an ``OP_CONST`` and whose ``x[e]`` reads one :class:`ArrayView` with a constant stride.  Chains
    with the same stride and consecutive first elements (the interleaved partial sums of
    :func:`smcgen.laws.blocks.gl.split_dot`) form one :class:`LoopGroup`.

    Parameters
    ----------
    prog : Program
        The program (after :func:`eliminate_common_subexpressions`, so a product used twice is seen).
    arrays : sequence of ArrayView
        Input ranges laid out contiguously in memory.
    min_loop : int, optional
        Shorter chains stay straight-line code.

    Returns
    -------
    list of LoopGroup
        Sorted by anchor.
    """
    users = prog.users()
    step = _accumulate_steps(prog, arrays, users)
    chains = [c for c in _chains(step, users) if len(c.steps) >= min_loop]
    groups = _group_chains(chains)
    groups.sort(key=lambda g: g.anchor)
    return groups


def _accumulate_steps(prog: Program, arrays: Sequence[ArrayView], users) -> dict[int, tuple]:
    """Every ``acc = prev + c * x[e]`` of ``prog``: ``{index: (prev, term, view, element, constant)}``
    (the product used once, ``c`` an ``OP_CONST``, ``x[e]`` an element of one of ``arrays``)."""
    def view_of(k):
        ins = prog[k]
        if ins.op != ca.OP_INPUT:
            return None
        i, nz = ins.input
        for v in arrays:
            if v.input == i and v.first <= nz < v.first + v.length:
                return v
        return None

    def term(k):
        """(view, element, constant) of c * x[e] used once, else None."""
        ins = prog[k]
        if ins.op != ca.OP_MUL or len(users[k]) != 1 or len(ins.args) != 2:
            return None
        a, b = ins.args
        if prog[a].op == ca.OP_CONST and view_of(b) is not None:
            return view_of(b), prog[b].input[1], prog[a].value
        if prog[b].op == ca.OP_CONST and view_of(a) is not None:
            return view_of(a), prog[a].input[1], prog[b].value
        return None

    step: dict[int, tuple] = {}  # ADD k = prev + term -> (prev, term k, view, element, constant)
    for ins in prog.instructions:
        if ins.op != ca.OP_ADD or len(ins.args) != 2:
            continue
        t = term(ins.args[1])
        if t is not None:
            step[ins.index] = (ins.args[0], ins.args[1]) + t
    return step


def _chains(step: dict[int, tuple], users) -> list[Chain]:
    """The accumulate steps linked into runs (each step the only user of the previous one), each run
    split where the array or the stride changes."""
    nxt: dict[int, int] = {}
    for k, (prev, *_rest) in step.items():
        if prev in step and users[prev] == [k]:
            nxt[prev] = k
    heads = [k for k in step if not (step[k][0] in nxt and nxt[step[k][0]] == k)]

    def chain(ks) -> Chain:
        return Chain(list(ks), step[ks[0]][2], [step[k][3] for k in ks], [step[k][4] for k in ks], [step[k][1] for k in ks])

    chains: list[Chain] = []
    for h in sorted(heads):
        run = [h]
        while run[-1] in nxt:
            run.append(nxt[run[-1]])
        cur: list[int] = []  # split where the array or the stride changes
        for k in run:
            if cur:
                v0, e0 = step[cur[0]][2], step[cur[0]][3]
                ok = step[k][2] == v0
                if ok and len(cur) >= 2:
                    ok = step[k][3] - step[cur[-1]][3] == step[cur[1]][3] - e0
                if ok and len(cur) == 1:
                    ok = step[k][3] > step[cur[-1]][3]
                if not ok:
                    chains.append(chain(cur))
                    cur = []
            cur.append(k)
        if cur:
            chains.append(chain(cur))
    return chains


def _group_chains(chains: list[Chain]) -> list[LoopGroup]:
    """Chains of one array and stride whose first elements are consecutive (interleaved partial sums),
    up to ``stride`` of them, grouped into one :class:`LoopGroup` each."""
    by_key: dict[tuple, list[Chain]] = {}
    for c in chains:
        by_key.setdefault((c.view, c.stride), []).append(c)
    groups = []
    for (view, stride), cs in by_key.items():
        cs.sort(key=lambda c: c.steps[0])
        used: set[int] = set()
        for c in cs:
            if id(c) in used:
                continue
            members = [c]
            used.add(id(c))
            while len(members) < stride:
                e = c.elems[0] + len(members)
                cands = [d for d in cs if id(d) not in used and d.elems[0] == e]
                if not cands:
                    break
                d = min(cands, key=lambda d: abs(d.steps[0] - members[-1].steps[0]))
                members.append(d)
                used.add(id(d))
            groups.append(LoopGroup(max(x.steps[0] for x in members), members, min(len(x.steps) for x in members)))
    return groups


def _fusable(a: LoopGroup, b: LoopGroup) -> bool:
    """Groups over the same elements (two dot products of one history): one loop, one interleaved table,
    each element loaded once.  (GCC -O2 vectorises such a loop; wider fusions it leaves scalar.)"""
    return (a.trips == b.trips and len(a.chains) == len(b.chains) and a.chains[0].view == b.chains[0].view
            and a.chains[0].stride == b.chains[0].stride
            and [c.elems[0] for c in a.chains] == [c.elems[0] for c in b.chains])


def fuse_loops(prog: Program, groups: Sequence[LoopGroup]) -> list[list[int]]:
    """Loops as lists of group indices: groups with the same elements whose seeds need no loop result share one loop.

    At most :data:`MAX_ACCUMULATORS` accumulators share a loop (wider fusions measured slower).

    Parameters
    ----------
    prog : Program
        The program.
    groups : sequence of LoopGroup
        From :func:`find_loops`.
    """
    provided = {r for g in groups for r in g.results()}
    tainted = [False] * len(prog)  # the value depends on some loop's result
    for ins in prog.instructions:
        tainted[ins.index] = ins.index in provided or any(tainted[a] for a in ins.args)
    loops: list[list[int]] = []
    for g in sorted(range(len(groups)), key=lambda g: groups[g].anchor):
        root = not any(tainted[s] for s in groups[g].seeds(prog))
        home = None
        if root:
            for lp in loops:
                if (lp[0] >= 0 and _fusable(groups[lp[0]], groups[g])
                        and sum(len(groups[h].chains) for h in lp) + len(groups[g].chains) <= MAX_ACCUMULATORS):
                    home = lp
                    break
        if home is None:
            loops.append([g] if root else [-1, g])  # -1 marks a loop that takes no partner
        else:
            home.append(g)
    return [[g for g in lp if g >= 0] for lp in loops]


# --- scheduling ---------------------------------------------------------------------------------

INLINE_FUNCTIONS = {ca.OP_FABS, ca.OP_SQRT, ca.OP_COPYSIGN}  # compiled to instructions, not calls


def is_call(op: int, math_functions) -> bool:
    """A library call (``pow``, ``exp``, ``fmin``, ...): in ``math_functions`` and not compiled inline.

    Parameters
    ----------
    op : int
        CasADi operation code.
    math_functions : mapping
        The operations printed as ``<math.h>`` functions.
    """
    return op in math_functions and op not in INLINE_FUNCTIONS


def call_cones(prog: Program, alive: Sequence[bool], looped: Iterable[int], math_functions) -> set[int]:
    """Library calls and their operation ancestors, unless they depend on a loop's result.

    Printing them first (in CasADi's relative order) keeps fewer values live across the calls.

    Parameters
    ----------
    prog : Program
        The program.
    alive : sequence of bool
        Liveness of each instruction.
    looped : iterable of int
        Instructions computed inside a loop.
    math_functions : mapping
        The operations printed as ``<math.h>`` functions.
    """
    looped = set(looped)
    tainted = [False] * len(prog)
    for ins in prog.instructions:
        tainted[ins.index] = ins.index in looped or any(tainted[a] for a in ins.args)
    out: set[int] = set()
    for ins in prog.instructions:
        k = ins.index
        if not alive[k] or tainted[k] or k in looped or not is_call(ins.op, math_functions):
            continue
        stack = [k]
        while stack:
            j = stack.pop()
            if j in out or prog[j].is_leaf:
                continue
            out.add(j)
            stack.extend(prog[j].args)
    return out
