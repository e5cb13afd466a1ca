"""The C of every law and plant, below everything that compiles it: the C tree (``c/``: one file per model under
``models/``, the shared co-simulation layer and the FMI adapters under ``src/``, the FMI headers under
``include/``; linked as ``fmu/`` at the top of the repository), the compiler and its flags (:mod:`.compiler`), and
the model builder that turns a law's or plant's description into its variables, config.h, params.h and generated C
(``_models``, ``_variables``, ``_codegen``). The FMU exporter (:mod:`nonholo_ctrl.fmi`) and the native kernels
(:mod:`nonholo_ctrl.native`) both build on it."""
