"""Progress bars for long calls: tqdm's where it is installed (it is not a dependency), nothing
otherwise, wrapped around the callbacks the native calls already make."""


def _tqdm():
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm


def stages(progress, callback):
    """`(callback, close)` for `train` / `run`: with `progress` and tqdm, a bar that counts the
    pipeline's stages and names the current one, calling `callback(stage)` too."""
    tqdm = _tqdm() if progress else None
    if tqdm is None:
        return callback, lambda: None
    bar = tqdm(desc="latentbn", unit=" stage")

    def each(stage):
        bar.set_postfix_str(stage, refresh=False)
        bar.update(1)
        if callback is not None:
            callback(stage)

    return each, bar.close


def iterations(progress, total, callback):
    """`(callback, close)` for a GP-LVM fit of at most `total` steps: with `progress` and tqdm,
    a bar of the steps with the bound, calling `callback(iteration, bound)` too."""
    tqdm = _tqdm() if progress else None
    if tqdm is None:
        return callback, lambda: None
    bar = tqdm(desc="GP-LVM", total=total, unit=" step")

    def each(iteration, bound):
        bar.set_postfix_str(f"bound {bound:.1f}", refresh=False)
        bar.update(iteration - bar.n)
        if callback is not None:
            callback(iteration, bound)

    return each, bar.close
