"""Pickle support for python-control's state-space systems.

``control.StateSpace`` (0.10) keeps two lambdas made in its ``__init__`` (the update and output
functions of its nonlinear-I/O base), so the standard pickle refuses it (python-control issue
1162). Results that hold one -- the flight studies' loops -- must cross from a worker process and
go into the cache, so a reducer is registered here: a system is rebuilt from what defines it,
its matrices, sampling time, name and signal labels; the lambdas follow from those. An
interconnection of linear systems (``LinearICSystem``, what ``ct.interconnect`` returns) comes
back as the plain ``StateSpace`` of the same matrices and labels: the same system, without the
record of the parts it was built from (nothing here reads that record after a study). Importing
this module registers both (``tools.cache`` does).

A time response's signals (``control.iosys.NamedSignal``, an ndarray with signal and trace labels)
pickle as plain arrays and lose their labels, after which indexing them by name fails; they are
rebuilt with their labels too.
"""

import copyreg
import warnings

import control as ct
import numpy as np

__all__ = ["rebuild_state_space", "rebuild_named_signal"]


def rebuild_state_space(A, B, C, D, dt, name, inputs, outputs, states):
    """The system ``_reduce_state_space`` took apart."""
    with warnings.catch_warnings():            # a name that repeats one in this process is expected here
        warnings.simplefilter("ignore")
        return ct.StateSpace(A, B, C, D, dt, name=name, inputs=inputs, outputs=outputs, states=states,
                             remove_useless_states=False)


def _reduce_state_space(sys):
    return rebuild_state_space, (sys.A, sys.B, sys.C, sys.D, sys.dt, sys.name, list(sys.input_labels),
                                 list(sys.output_labels), list(sys.state_labels))


def rebuild_named_signal(values, signal_labels, trace_labels, data_shape):
    """The labelled signal ``_reduce_named_signal`` took apart."""
    signal = ct.iosys.NamedSignal(values, signal_labels, trace_labels)
    signal.data_shape = data_shape
    return signal


def _reduce_named_signal(signal):
    return rebuild_named_signal, (np.asarray(signal), getattr(signal, "signal_labels", None),
                                  getattr(signal, "trace_labels", None), getattr(signal, "data_shape", signal.shape))


for _kind in (ct.StateSpace, ct.statesp.LinearICSystem):
    copyreg.pickle(_kind, _reduce_state_space)
copyreg.pickle(ct.iosys.NamedSignal, _reduce_named_signal)
