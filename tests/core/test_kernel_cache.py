"""numba's cache must see an edit to any kernel module, not only the cached function's own file."""

import shutil

from flexarm_core import _kernel_cache as kc
from flexarm_core import kernel as K


def test_every_kernel_entry_point_is_stamped_with_all_kernel_sources():
    names = {p.name for p in kc._kernel_sources()}
    assert {"kernel_loop.py", "kernel_plant.py", "kernel_control.py", "kernel_metrics.py",
            "kernel_slots.py", "kernel_adaptive.py", "discretize.py"} <= names
    from flexarm_core import kernel_adaptive as KA

    for fn in (K.run_one, K.run_batch, K.design_into, K.compute_metrics, K.step_plant,
               KA.adapt_step):
        locator = fn._cache._impl._locator
        assert isinstance(locator, kc._KernelStamp), fn
        assert locator.get_source_stamp() == ("flexarm-kernel-sources", kc._STAMP)


def test_an_edit_to_a_callee_module_changes_the_stamp(tmp_path, monkeypatch):
    # a copy of the package's kernel sources; editing kernel_plant.py (which run_one inlines
    # from another file) must change the stamp every cached kernel function carries
    for p in kc._kernel_sources():
        shutil.copy(p, tmp_path / p.name)
    monkeypatch.setattr(kc, "_HERE", tmp_path)
    before = kc._stamp()
    plant = tmp_path / "kernel_plant.py"
    plant.write_text(plant.read_text() + "\n# an edit\n")
    assert kc._stamp() != before
