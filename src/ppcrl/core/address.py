"""Calls from one compiled function to another through an address given at run time.

Numba links a callee's whole compiled module into every caller and optimizes and
generates machine code for it again there. For the tile kernel's lane loops (large,
vectorized, called from one driver loop) that doubled the cold compile. `by_address`
gives an intrinsic that calls the callee's compiled function through an address passed
in at run time instead, so each lane loop is compiled once, cached on its own, and the
caller stays small.

    call = by_address("lane", index, argtypes, restype)   # an intrinsic
    # in compiled code:  call(addresses, *args)            # addresses: UniTuple(int64, n)
    # from Python:       addresses[index] = address_of(lane_fn, argtypes, restype)

The intrinsic checks the call site's types against `argtypes` when the caller is typed;
`address_of` compiles (or loads) the callee for exactly those and checks its return type.
The callee uses Numba's internal calling convention; its status (an exception raised) is
propagated like any other call's.
"""

from typing import Any

from numba.core import cgutils
from numba.core import types as nbt
from numba.core.errors import TypingError
from numba.extending import intrinsic


def address_of(dispatcher: Any, argtypes: tuple, restype: Any) -> int:
    """Address of the compiled function `dispatcher` for `argtypes` (compiled, or loaded
    from the cache, if needed); its return type must be `restype`."""
    dispatcher.compile(argtypes)
    cres = dispatcher.overloads[argtypes]
    if cres.signature.return_type != restype:
        raise TypeError(
            f"{dispatcher.py_func.__name__}{argtypes} returns "
            f"{cres.signature.return_type}, not {restype}"
        )
    address = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
    if not address:  # pragma: no cover - a Numba layout this module does not know
        raise RuntimeError(f"no compiled code for {dispatcher.py_func.__name__}{argtypes}")
    return int(address)


def by_address(name: str, index: int, argtypes: tuple, restype: Any) -> Any:
    """Intrinsic `call(addresses, *args)`: call the compiled function `name` for
    `argtypes`, returning `restype`, at `addresses[index]`. Typing the caller does not
    compile the callee (so the two can be compiled apart, even in two processes)."""
    argtypes = tuple(argtypes)

    @intrinsic
    def call(typingctx, addresses, *args):
        if tuple(args) != argtypes:
            raise TypingError(f"{name} is called by address for {argtypes}, not {tuple(args)}")
        if not (
            isinstance(addresses, nbt.UniTuple)
            and addresses.dtype == nbt.int64
            and index < addresses.count
        ):
            raise TypingError(f"{name}: addresses must be a tuple of > {index} int64")
        sig = restype(addresses, nbt.StarArgTuple(argtypes))

        def codegen(context, builder, sig, llargs):
            fnty = context.call_conv.get_function_type(restype, argtypes)
            ptr = builder.inttoptr(builder.extract_value(llargs[0], index), fnty.as_pointer())
            status, res = context.call_conv.call_function(
                builder, ptr, restype, argtypes, cgutils.unpack_tuple(builder, llargs[1])
            )
            with builder.if_then(status.is_error, likely=False):
                context.call_conv.return_status_propagate(builder, status)
            return res

        return sig, codegen

    return call
