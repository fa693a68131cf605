"""Figure: one limit cycle of ``high_speed_car`` (native compiled path, yaw dampers as states).

115 m/s from 5 mm on w1, 6 s, case ``[contact_forces]`` (Shen-Hedrick-Elkins, mu 0.3), rtol 1e-8;
the last 0.5 s of w1.y, the front left yaw damper's force and the floor's lateral acceleration
above the front bogie. Writes ``high_speed_car_limit_cycle.png`` next to this file
(``docs/vehicle_model.md``, "Yaw dampers in the time simulations"). About 40 s on one core.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from native_model.vehicle.model import vehicle_model  # noqa: E402
from native_model.vehicle.simulation import simulate  # noqa: E402
from railcore.case_file import load_case  # noqa: E402
from validation.compare import dominant_frequency  # noqa: E402

V, T = 115.0, 6.0


def main() -> Path:
    case = load_case("high_speed_car")
    r = simulate(vehicle_model(case, forces=case.contact_forces), V, y0=5e-3, t_end=T, rtol=1e-8, atol=1e-11,
                 engine="compiled", output_period=5e-4)
    last = r.t >= T - 0.5
    t = r.t[last]
    y = r.lateral("w1")[last]
    f = dominant_frequency(t, y)
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 6.5), sharex=True)
    axes[0].plot(t, 1e3 * y, color="C0")
    axes[0].set_ylabel("w1.y (mm)")
    axes[0].set_title(f"high_speed_car at {V:g} m/s ({3.6 * V:.0f} km/h): limit cycle, "
                      f"{1e3 * np.max(np.abs(y)):.3f} mm, {f:.2f} Hz")
    axes[1].plot(t, 1e-3 * r.series("yaw_damper.b1.left")[last], color="C1", label="yaw_damper.b1.left")
    axes[1].plot(t, 1e-3 * r.series("yaw_damper.b2.left")[last], color="C2", label="yaw_damper.b2.left")
    axes[1].set_ylabel("damper force on frame (kN)")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].plot(t, r.series("floor.b1.ay")[last], color="C3", label="floor.b1.ay")
    axes[2].plot(t, r.series("floor.mid.ay")[last], color="C4", label="floor.mid.ay")
    axes[2].set_ylabel("floor a_y (m/s$^2$)")
    axes[2].set_xlabel("t (s)")
    axes[2].legend(loc="upper right", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = Path(__file__).with_name("high_speed_car_limit_cycle.png")
    fig.savefig(out, dpi=110)
    return out


if __name__ == "__main__":
    print(main())
