"""Cuckoo search (Yang & Deb 2009) in parts; :mod:`fost_study.cuckoo_search` is its interface.

* :mod:`.config`: settings, search box, result;
* :mod:`.levy`: Lévy steps (Mantegna's algorithm);
* :mod:`.checkpoint`: the resumable run state;
* :mod:`.search`: the optimiser.
"""
