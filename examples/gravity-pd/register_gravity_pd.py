"""The same controller without installing anything: ``wbc --plugin register_gravity_pd …``
imports this module before the command runs, and :func:`wbc.controller.register` adds it."""

from gravity_pd import GravityPD

from wbc.controller import register

register("gravity-pd", GravityPD)
