"""Deployable controllers: the designed MPC as library-free C99 (:mod:`.export`), host
builds through ctypes for verification and timing (:mod:`.native`) and the measured
iteration bound of a design (:mod:`.bound`)."""

from .export import PRECISIONS, CExport, export_c
from .native import CompilerWarning, NativeController, compile_shared, find_compiler

__all__ = ["PRECISIONS", "CExport", "CompilerWarning", "NativeController", "compile_shared",
           "export_c", "find_compiler"]
