"""The cart-table (paper Fig. 2) in MuJoCo, the same model as the reference and pybullet engines.

MJCF written from ``CartTableParams``: body ``table`` on a hinge ``pivot`` about +y at the origin
(mass m_t, COM at l_t on its axis, inertia I_p about the pivot), body ``cart`` (point mass M) on a
slide ``slider`` along the table's x axis at height z_c. The rolling resistance -c ẋ is the
slider's MuJoCo joint damping. No geoms, hence no contacts. The cart force is ``qfrc_applied`` on
the slider (``mujoco_base``, force mode), held over the pass.

Accuracy: MuJoCo's RK4 integrator with ``substeps`` = 4 steps of 2.5 ms per 10 ms pass is the
reference engine's own scheme and step, so the two agree to rounding (measured in
tests/test_cart_table_engines.py), far inside the tolerance pybullet's Euler needs. The cart is
a point mass, but MuJoCo refuses a moving body without rotational inertia: it gets
``CART_INERTIA``, which adds 2e-12 of I_p to the table (below rounding of the comparison).
"""
from __future__ import annotations

from ..engines.base import SignalStore
from ..engines.mujoco_base import FORCE, PASSIVE, MujocoEngine
from .cart_table_common import CAMERA_VIEW, CartTableScripts
from .cart_table_params import DEFAULT_PARAMS, CartTableParams


CART_INERTIA = 1e-12  # kg·m², the least MuJoCo accepts with margin (its floor is 1e-15)


def cart_table_mjcf(prm: CartTableParams, timestep: float) -> str:
    """MJCF of the cart-table; frames as the reference engine's (cart_table_common)."""
    i_com = prm.table_inertia_pivot - prm.table_mass * prm.table_com_height ** 2
    return f"""<mujoco model="cart_table">
  <option timestep="{timestep!r}" gravity="0 0 {-prm.gravity!r}" integrator="RK4"/>
  <worldbody>
    <body name="table" pos="0 0 0">
      <joint name="pivot" type="hinge" axis="0 1 0" pos="0 0 0"/>
      <inertial pos="0 0 {prm.table_com_height!r}" mass="{prm.table_mass!r}"
                diaginertia="{i_com!r} {i_com!r} {i_com!r}"/>
      <body name="cart" pos="0 0 {prm.z_c!r}">
        <joint name="slider" type="slide" axis="1 0 0" damping="{prm.rolling_resistance!r}"/>
        <inertial pos="0 0 0" mass="{prm.cart_mass!r}" diaginertia="{CART_INERTIA!r} {CART_INERTIA!r} {CART_INERTIA!r}"/>
      </body>
    </body>
  </worldbody>
</mujoco>"""


class MujocoCartTable(CartTableScripts, MujocoEngine):
    """Cart-table in MuJoCo; handles and aliases as in ``cart_table_common``."""

    scene_name = "cart_table"
    substeps = 4  # RK4 steps of 2.5 ms per 10 ms pass: the reference engine's max_step

    def __init__(self, signals: SignalStore | None = None,
                 params: CartTableParams = DEFAULT_PARAMS) -> None:
        self.params = params  # mjcf() needs it, and the base constructor calls mjcf()
        super().__init__(signals)

    def mjcf(self) -> str:
        return cart_table_mjcf(self.params, timestep=0.01 / self.substeps)

    def build(self) -> None:
        prm = self.params
        identity = (0.0, 0.0, 0.0, 1.0)
        pivot = self.add_joint("pivot", "pivot", mode=PASSIVE)
        table = self.add_shape("Table", "table", parent=pivot, offset=((0.0, 0.0, prm.z_c), identity))
        slider = self.add_joint("slider", "slider", parent=table, mode=FORCE,
                                force_limit=prm.force_limit)
        self.add_shape("Cart", "cart", parent=slider)
        self.add_vision_sensor("Camera", **CAMERA_VIEW)
