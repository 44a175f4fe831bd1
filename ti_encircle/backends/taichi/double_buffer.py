"""One half of a double buffer, chosen at run time, for the fused kernels.

The fused explicit kernel keeps a member's state in one of two buffers and alternates between
them. Written as ``if par == 0: pass(a, b) else: pass(b, a)``, every stage, feature and record
of a step is inlined twice (Taichi inlines a ``ti.func`` at each call site), which doubled the
kernel and made its compile time with Taichi's control-flow-graph optimisation on several minutes.
Here both buffers are one array with a leading parity axis, shape (2, B, ...), and
:class:`Half` is the half ``which`` of it: ``Half(state, par)[b, i, c]`` is
``state[par, b, i, c]``, with ``par`` a run-time value. So the pass has one call site, reading
``Half(state, par)`` and writing ``Half(state, 1 - par)``. A :class:`Half` is passed to the stages
as a ``ti.template()`` argument and indexed like the (B, ...) array it stands for; it adds one
index to each access and copies nothing. Importing this module compiles nothing.
"""

from taichi.lang import impl


class Half:
    """The half ``which`` (0 or 1; a Taichi expression) of a (2, B, ...) ndarray ``pair``.

    Created inside a kernel, where ``pair`` is the kernel's ndarray argument. Supports what the
    stages do with a (B, ...) state array: ``x[b, i, c]`` (read, write, augmented assignment)
    and ``x.shape`` (the shape without the parity axis).
    """

    #: Taichi's frontend warns at every call of a Python callable in a kernel unless the callable
    #: carries this attribute; constructing a :class:`Half` is safe (it runs at compile time,
    #: builds no code) and ``False`` keeps Taichi from treating it as a ``ti.func``.
    _is_taichi_function = False

    def __init__(self, pair, which):
        self.pair = pair
        self.which = which

    @property
    def shape(self):
        return self.pair.shape[1:]

    def __getitem__(self, key):
        if not isinstance(key, tuple):
            key = (key,)
        return impl.subscript(None, self.pair, self.which, *key)
