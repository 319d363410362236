"""The MuJoCo loop's kernels compiled ahead of time, at install, and their loader.

A run of the MuJoCo plant spends its loop in two numba kernels
(:func:`coopmj.kernels.mujoco_loop.run_periods` and
:func:`coopmj.kernels.mujoco_loop.control_period`). Under numba's JIT every process pays for
numba itself (its import and the set-up of its registries at the first cache load, about
0.9 s on the reference host) and the first run compiles for 14 s, when the main job's
whole loop takes about a second. So the install compiles these two kernels, unchanged,
into an extension module with numba's ahead-of-time compiler (:mod:`.build`, run by the
build hook ``hatch_build.py``), and a run calls that module without importing numba
(:mod:`.load`).

- :mod:`.exports`: what is compiled and with which argument types (no numba).
- :mod:`.build`: the compiler (numba's ``pycc``), ``python -m coopmj.aot.build``.
- :mod:`.load`: the kernels a plant calls: the compiled module while it was built from the
  sources present (the kernels' folder, :mod:`coopmj.kernels`, and this package's table
  and compiler) by this Python, else numba's JIT.
  Every argument of a compiled kernel is checked against its exported type before the
  call, since compiled code does not check types.

Both give the same run bit for bit, and both release the GIL while a kernel runs
(``tests/test_aot.py``); ``COOPMJ_KERNELS=jit`` takes the JIT always. Rebuilding by hand
needs what the install needs: numba, setuptools and a C compiler.
"""
