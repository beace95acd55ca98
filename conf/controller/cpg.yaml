# The paper's open-loop CPG: the oscillator network of the `cpg` group, with the coupling of the `gait` group,
# mapped to hip and knee angles by the `mapping` group (equations 1-5). It senses only the clock.
name: cpg
