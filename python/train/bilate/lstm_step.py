"""One closed-loop step of an `LstmModel` in torch, the LSTM cell written out (issue 17).

`nn.LSTM` called on a sequence of length 1 pays for the sequence machinery (oneDNN's RNN
primitive, ~270 µs of a ~330 µs step on the 2-core VM); one step of a 2x50 LSTM is three small
matrix products. `LstmStepper` computes the same step from the same parameters with a fixed,
short list of torch calls on tensors allocated once:

    gates_k = [x_k, h_k] @ [W_ih_k, W_hh_k]ᵀ + (b_ih_k + b_hh_k)    one addmm per layer
    i, f, o = sigmoid(gates_k[i, f, o]);  g = tanh(gates_k[g])       gates reordered i, f, o, g
    c_k = f ⊙ c_k + i ⊙ g;  h_k = o ⊙ tanh(c_k)                      in place
    y = h_top @ W_headᵀ + b_head                                    one addmm

The inputs and recurrent states of all layers share one row buffer [x | h_0 | h_1 | ...], so
layer k's input [h_{k-1} new | h_k old] is a contiguous slice and nothing is copied between
layers or steps. Gradients are off (`torch.inference_mode`), the parameters are copied once
at construction (later changes to the module do not reach the stepper: build a new one).

Numbers: the same function as `nn.LSTM` + `nn.Linear`, summed in another order (other
kernels), so equal to float32 rounding, not bit for bit (tests: < 1e-5 over a sequence with
carried state and a reset). Training and batched evaluation keep `nn.LSTM`.
"""

from __future__ import annotations

import numpy as np
import torch

from bilate.models import LstmModel


def _own(t: torch.Tensor) -> torch.Tensor:
    """A contiguous float32 copy of `t` that shares no memory with it (`contiguous()` alone
    returns a parameter itself when it already is one)."""
    return t.detach().float().clone(memory_format=torch.contiguous_format)


def _gate_rows(hidden_size: int) -> torch.Tensor:
    """Row order that turns PyTorch's stacked gates (i, f, g, o) into (i, f, o, g)."""
    h = hidden_size
    return torch.cat(
        [torch.arange(0, 2 * h), torch.arange(3 * h, 4 * h), torch.arange(2 * h, 3 * h)]
    )


class LstmStepper:
    """`LstmModel`'s LSTM + head one step at a time for `batch` rows, state carried inside.

    `step(z)` takes the normalised inputs z [batch, D] or [D] (any float dtype; cast to
    float32 on the way in) and returns the normalised outputs as a float32 numpy array
    [batch, D_out] that the next `step` overwrites. `reset()` returns the state to the
    model's initial state (zeros, or its learned `h0`, `c0`).
    """

    def __init__(self, model: LstmModel, batch: int = 1) -> None:
        config = model.config
        d, h, layers = config.input_dim, config.hidden_size, config.num_layers
        self.batch = batch
        """Rows stepped together (independent episodes)."""
        self.input_dim = d
        """Input channels D."""
        rows = _gate_rows(h)
        with torch.inference_mode():
            self._row = torch.zeros(batch, d + layers * h)  # [x | h_0 | ... | h_{L-1}]
            self._cells = torch.zeros(layers, batch, h)
            self._layers = []
            lstm = model.lstm
            for k in range(layers):
                w_ih = getattr(lstm, f"weight_ih_l{k}").detach().float()
                w_hh = getattr(lstm, f"weight_hh_l{k}").detach().float()
                bias = getattr(lstm, f"bias_ih_l{k}").detach() + getattr(lstm, f"bias_hh_l{k}")
                weight_t = _own(torch.cat([w_ih, w_hh], dim=1)[rows].t())
                bias = _own(bias[rows].reshape(1, 4 * h).expand(batch, 4 * h))
                gates = torch.empty(batch, 4 * h)
                start = 0 if k == 0 else d + (k - 1) * h
                width = (d if k == 0 else h) + h
                self._layers.append(
                    (
                        bias,
                        self._row[:, start : start + width],
                        weight_t,
                        gates,
                        gates[:, : 3 * h],  # sigmoid: i, f, o
                        gates[:, 3 * h :],  # tanh: g, then tanh(c)
                        gates[:, :h],
                        gates[:, h : 2 * h],
                        gates[:, 2 * h : 3 * h],
                        self._cells[k],
                        self._row[:, d + k * h : d + (k + 1) * h],  # h_k, overwritten
                    )
                )
            top = self._row[:, d + (layers - 1) * h :]
            head_w = _own(model.head.weight.t())
            head_b = _own(model.head.bias.reshape(1, -1).expand(batch, -1))
            self._output = torch.empty(batch, config.output_dim)
            self._head = (head_b, top, head_w)
            self._h0 = self._c0 = None
            if model.h0 is not None and model.c0 is not None:
                self._h0 = _own(model.h0.reshape(1, layers * h).expand(batch, layers * h))
                self._c0 = _own(model.c0.unsqueeze(1).expand(layers, batch, h))
        self._input_np = self._row.numpy()[:, :d]
        self._output_np = self._output.numpy()
        self.reset()

    def reset(self) -> None:
        """Every layer's (h, c) back to the model's initial state: the start of new episodes."""
        with torch.inference_mode():  # the buffers are inference tensors
            self._row.zero_()
            self._cells.zero_()
            if self._h0 is not None and self._c0 is not None:
                self._row[:, self.input_dim :].copy_(self._h0)
                self._cells.copy_(self._c0)

    def step(self, z: np.ndarray) -> np.ndarray:
        """One step on normalised inputs z [batch, D] (or [D] for batch 1) → outputs [batch,
        D_out] float32, a view the next call overwrites (copy or consume it first)."""
        self._input_np[...] = z
        addmm, sigmoid_, tanh_, tanh, mul = (
            torch.addmm,
            torch.sigmoid_,
            torch.tanh_,
            torch.tanh,
            torch.mul,
        )
        with torch.inference_mode():
            for bias, xh, weight_t, gates, sig, tnh, i, f, o, c, h in self._layers:
                addmm(bias, xh, weight_t, out=gates)
                sigmoid_(sig)
                tanh_(tnh)
                c.mul_(f).addcmul_(i, tnh)
                tanh(c, out=tnh)
                mul(o, tnh, out=h)
            head_b, top, head_w = self._head
            addmm(head_b, top, head_w, out=self._output)
        return self._output_np
