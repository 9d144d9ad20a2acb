"""The figure of ``experiment=frame_transform``."""

from __future__ import annotations

from torchgf.plotting._canvas import subplots


def plot_frame_transform(*, retina_deg, eye_deg, decoded_head_deg, unit_weights, unit_preferred_deg,
                         retina_centers, eye_centers, losses, error_before, error_after):
    """Four panels: the decoded target-in-head over (target-in-eye, eye-in-head), its error, the
    learned weights of one output unit, and the learning curve with the error distributions."""
    # numpy arrays for matplotlib (it converts tensors through a deprecated __array__ path)
    retina_deg, eye_deg, decoded_head_deg, unit_weights = (
        t.detach().cpu().numpy() for t in (retina_deg, eye_deg, decoded_head_deg, unit_weights))
    fig, axes = subplots(1, 4, figsize=(17, 4.2))
    extent = [float(eye_deg.min()), float(eye_deg.max()), float(retina_deg.min()), float(retina_deg.max())]

    ax = axes[0]
    im = ax.imshow(decoded_head_deg, origin="lower", extent=extent, cmap="coolwarm", aspect="auto")
    cs = ax.contour(eye_deg[0], retina_deg[:, 0], decoded_head_deg, levels=range(-80, 81, 20), colors="k", linewidths=0.6)
    ax.clabel(cs, fontsize=7, fmt="%d°")
    ax.set(title="decoded target-in-head (°)", xlabel="eye-in-head e (°)", ylabel="target-in-eye r (°)")
    fig.colorbar(im, ax=ax)

    ax = axes[1]
    im = ax.imshow(abs(decoded_head_deg - (retina_deg + eye_deg)), origin="lower", extent=extent, cmap="magma", aspect="auto")
    ax.set(title="|decoded − (r + e)| (°)", xlabel="eye-in-head e (°)", ylabel="target-in-eye r (°)")
    fig.colorbar(im, ax=ax)

    ax = axes[2]
    ext = [float(eye_centers.min()), float(eye_centers.max()), float(retina_centers.min()), float(retina_centers.max())]
    lim = float(abs(unit_weights).max())
    im = ax.imshow(unit_weights, origin="lower", extent=ext, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
    ax.plot([ext[0], ext[1]], [unit_preferred_deg - ext[0], unit_preferred_deg - ext[1]], "k--", lw=0.8, label="r + e = h_k")
    ax.set(title=f"weights W[k] of the unit h_k = {round(unit_preferred_deg) + 0:.0f}°", xlabel="eye unit (°)", ylabel="retina unit (°)",
           xlim=ext[:2], ylim=ext[2:])
    ax.legend(loc="upper right", fontsize=7)
    fig.colorbar(im, ax=ax)

    ax = axes[3]
    ax.semilogy(range(1, len(losses) + 1), losses, color="C0")
    ax.set(title="learning", xlabel="epoch", ylabel="training MSE (log)")
    inset = ax.inset_axes([0.45, 0.45, 0.5, 0.45])
    hi = float(max(error_before.max(), error_after.max()))
    bins = [hi * i / 40 for i in range(41)]
    inset.hist(error_before.numpy(), bins=bins, alpha=0.6, label="before", color="C3")
    inset.hist(error_after.numpy(), bins=bins, alpha=0.6, label="after", color="C2")
    inset.set_xlabel("test error (°)", fontsize=7)
    inset.tick_params(labelsize=6)
    inset.legend(fontsize=6)
    fig.suptitle("Gain-field reference-frame transformation: target-in-eye × eye-in-head → target-in-head")
    fig.tight_layout()
    return fig
