"""The lab service: every saved trial of a lab store tracked on Dask, its state visible from every rig.

A use-case layer above labrig.track and the store: ``claims`` (who tracks
what, NFS-safe), ``state`` (the service's files in DATA/.labrig), ``scan``
(what each trial waits for), ``task`` (the work a Dask worker does),
``worker`` (the loop of ``labrig worker``), ``status`` (rows for ``labrig ls``
and the TUI), ``executors`` (Dask or in-process). See docs/lab-service.md.
"""
