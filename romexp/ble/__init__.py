"""romexp inside the Balloon Learning Environment (BLE 1.0.1): ``romexp-ble`` and its parts.

- ``runner``: the ``romexp-ble`` command (seeds, workers, results file, the table);
- ``worker``: the BLE side, run by BLE's own virtualenv (``make ble-setup``), imports no romexp;
- ``controller``: the romexp side of an episode, a ``romexp.agent.PressureNavigator``;
- ``stats``: mean +- SEM and paired differences; ``py311_shim``: BLE 1.0.1 on Python 3.11.
"""
