"""Processor-in-the-loop: a scenario's firmware unit on an emulated Cortex-M4F, in closed loop
with the plant on the host (`aerialmanip-cg pil`, docs/pil.md).

image.py builds the target image and the host library, emulator.py runs them, timing.py says what
the code costs in cycles and stack, loop.py closes the loop, report.py says what it found.
"""
