"""A study's batches as tasks of a Dask cluster (``dask.distributed``).

Outside the core, which imports numpy, scipy and numba only: this engine is for those who
installed the ``dask`` extra.  It has the interface of
:class:`multileg_ros.core.engines.LocalEngine`.
"""

import sys

__all__ = ['DaskEngine']


class DaskEngine:
    """Each batch one task on the cluster at ``scheduler``, or on a LocalCluster of
    ``workers`` processes of one thread each when ``scheduler`` is None.

    Every task runs its batch's bodies on one thread: the cluster's processes are the
    parallelism.
    """

    name = 'dask'

    def __init__(self, scheduler=None, workers=None):
        self.scheduler = scheduler
        self.workers = workers or 1

    @property
    def parallel_tasks(self):
        return self.workers

    def run(self, function, spec_dict, batches, collect):
        from dask.distributed import as_completed, Client, LocalCluster
        cluster = None
        if self.scheduler is None:
            cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(self.scheduler)
        try:
            futures = [client.submit(function, spec_dict, members, 1, pure=False)
                       for members in batches]
            print(f'{len(futures)} task(s) submitted to the Dask scheduler at '
                  f'{client.scheduler.address}', file=sys.stderr, flush=True)
            for future in as_completed(futures):
                collect(future.result())
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
