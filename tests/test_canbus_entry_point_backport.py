"""A third-party checksum algorithm is loaded whichever importlib.metadata found it: once the
importlib_metadata backport is imported (dask, a replay dependency, imports it), the stdlib's
``entry_points()`` returns the backport's EntryPoint objects, which are not the stdlib's class.
"""

import importlib_metadata

from estimator.canbus import e2e


def test_a_backport_entry_point_is_loaded_not_returned_as_a_factory():
    ep = importlib_metadata.EntryPoint(name="xor8_again", value="estimator.canbus.e2e:_make_xor8",
                                       group=e2e.ENTRY_POINT_GROUP)
    assert e2e.factory("xor8_again", {"xor8_again": ep}) is e2e.BUILTIN["xor8"]
