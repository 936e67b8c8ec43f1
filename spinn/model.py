"""The sPINN architecture (Supp. Disc. 7.3, Fig. 4a): signal encoder, decoder, adaptive-filter
(AF) network and the signal-tagged PINN.

Sizes the paper gives: encoding M = 47; encoder = three 1-D convolutions with ReLU, then the
augmented data y concatenated, then three linear layers (ReLU between); decoder = three
linear layers each followed by ReLU, then three transposed convolutions (ReLU between);
AF = four linear layers (ReLU between) -> BP beat; sPINN = six hidden layers of 100, tanh,
input 3 + M + |y| (r, z, t, the encoding and y), output (p, u_z, u_r).

Sizes the paper leaves open (our choices, options of `SPINN`): convolution channels
(16, 32, 32), kernel 5, stride 2, padding 2 (each halves the length); encoder/decoder linear
width 128; AF width 128.  Option ``time_features = K`` (default 0, the paper's plain t)
feeds t to the sPINN as sin(k t), cos(k t), k = 1..K instead: exactly periodic fields over
the beat and less spectral bias against the sharp systolic peak (a standard PINN input
embedding; r, z and the tag are unchanged).

Pressure split (our addition, option ``pressure_harmonics``): the sPINN's pressure is
p(r, z, t) = p_0(t) + z G(r, z, t).  p_0, the inlet pressure (the BP beat), is a trigonometric
series in t whose 2K + 1 coefficients a *pressure head* (four linear layers with ReLU, like
the AF network) computes from the standardised tag; the 6 x 100 tanh network outputs u_z,
u_r and G.  Why: the axial pressure drop over the domain is about 0.3 % of the pressure's
beat-to-beat range, below what one network output scaled to that range resolves, so p_z
(the flow's driving force) was noise.  Now p_z = G + z G_z is an output on its own scale,
p_0 is exactly periodic and continuous in t, and the BP beat at the L sample times is the
series itself.  K defaults to (L - 1) // 2, the trigonometric interpolant of an L-sample
beat (fewer harmonics leave up to 0.25 mmHg at the diastolic foot of real ABP beats, whose
end does not meet their start).

The *tag* that conditions the sPINN is [R^E, y] (M + k values): `encode` returns it; the
decoder and AF read its first M entries.  The sPINN works in the non-dimensional variables of
Supp. Disc. 7.4 (`spinn.physics.Scales`): r, z in units of a_bar, t = 2 pi t / T in
[0, 2 pi], velocities in U, pressure (p - p_ref) / P.  Inside `fields` the inputs are mapped
to [-1, 1] and the raw outputs are multiplied by fixed output scales (buffers
``out_shift``, ``out_scale`` for p_0, u_z, u_r and G, set from the training data by
`spinn.train`) so the network itself works with O(1) numbers; the tag is standardised by
fixed buffers (``code_shift``, ``code_scale``: the training beats' tags at the
start of phase 2) before it enters the sPINN.  `fields` returns the non-dimensional p, u_z,
u_r.
"""
from __future__ import annotations

import math

import torch
from torch import nn


def _conv_lengths(n: int, layers: int, kernel: int, stride: int, padding: int) -> list[int]:
    lengths = [n]
    for _ in range(layers):
        lengths.append((lengths[-1] + 2 * padding - kernel) // stride + 1)
    return lengths


def _mlp(sizes: list[int], act: type[nn.Module], last_act: bool = False) -> nn.Sequential:
    mods: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        mods.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_act:
            mods.append(act())
    return nn.Sequential(*mods)


class Encoder(nn.Module):
    """Signal beat (B, L), or (B, C, L) for C = ``n_signals`` channels, + augmented data
    (B, k) -> encoding R^E (B, M)."""

    def __init__(self, n_samples, n_aug, encoding, channels, kernel, width, n_signals=1):
        super().__init__()
        pad, stride = kernel // 2, 2
        self.lengths = _conv_lengths(n_samples, len(channels), kernel, stride, pad)
        if self.lengths[-1] < 1:
            raise ValueError(f"n_samples = {n_samples} is too short for {len(channels)} "
                             f"stride-2 convolutions; allowed: >= {2 ** len(channels)}")
        mods, c_in = [], n_signals
        for c in channels:
            mods += [nn.Conv1d(c_in, c, kernel, stride, pad), nn.ReLU()]
            c_in = c
        self.conv = nn.Sequential(*mods)
        self.flat = channels[-1] * self.lengths[-1]
        self.linear = _mlp([self.flat + n_aug, width, width, encoding], nn.ReLU)

    def forward(self, signal, aug):
        x = signal[:, None, :] if signal.dim() == 2 else signal
        h = self.conv(x).flatten(1)
        return self.linear(torch.cat([h, aug], dim=1))


class Decoder(nn.Module):
    """Encoding (B, M) -> reconstructed signal beat: the encoder's mirror; (B, L) for one
    channel, (B, C, L) for ``n_signals`` = C > 1."""

    def __init__(self, encoder: Encoder, encoding, channels, kernel, width, n_signals=1):
        super().__init__()
        pad, stride = kernel // 2, 2
        self.c0, self.l0 = channels[-1], encoder.lengths[-1]
        self.n_signals = n_signals
        self.linear = _mlp([encoding, width, width, encoder.flat], nn.ReLU, last_act=True)
        mods = []
        chans = list(channels[::-1]) + [n_signals]
        lengths = encoder.lengths[::-1]
        for i in range(len(channels)):
            l_in, l_out = lengths[i], lengths[i + 1]
            extra = l_out - ((l_in - 1) * stride - 2 * pad + kernel)
            mods.append(nn.ConvTranspose1d(chans[i], chans[i + 1], kernel, stride, pad,
                                           output_padding=extra))
            if i < len(channels) - 1:
                mods.append(nn.ReLU())
        self.deconv = nn.Sequential(*mods)

    def forward(self, code):
        h = self.linear(code).view(-1, self.c0, self.l0)
        out = self.deconv(h)
        return out[:, 0, :] if self.n_signals == 1 else out


class SPINN(nn.Module):
    """Signal encoder + decoder + AF network + signal-tagged PINN (Supp. Disc. 7.3).

    ``n_samples``: samples L of a beat; ``n_aug``: k augmented inputs; ``encoding``: M;
    ``hidden``, ``layers``: the sPINN's width and number of hidden layers (tanh).
    ``options``: ``channels`` (conv channels, default (16, 32, 32)), ``kernel`` (5),
    ``width`` (encoder/decoder linear width, 128), ``af_width`` (128), ``z_length``
    (domain length L_D / a_bar, non-dimensional, default 3.57 = 0.1 x the 4.35 cm segment
    over 1.22 mm), ``seed`` (weight initialisation, default 0), ``time_features`` (0),
    ``pressure_harmonics`` (K of the inlet-pressure series, default (n_samples - 1) // 2),
    ``pressure_conditioning`` (C, default 0: the 6 x 100 network also reads the series'
    mean and first C harmonics' coefficients, detached: the flow of the linearised tube is
    a linear function of the pressure harmonics, so the fields need not relearn the BP from
    the tag), ``time_series`` (K_t, default 0; exclusive with ``time_features``: the
    network reads r, z and the tag only and outputs, per field, the 2 K_t + 1 coefficients
    of a trigonometric series in t: exactly periodic fields, time derivatives through the
    basis, no spectral bias in t; a departure from the paper's t input), ``n_signals`` (C,
    default 1: the resistance; the encoder reads (B, C, L) signal beats, (B, L) when C is 1,
    and the decoder reconstructs the same layout).
    """

    def __init__(self, n_samples: int, n_aug: int, encoding: int = 47, hidden: int = 100,
                 layers: int = 6, **options):
        super().__init__()
        for name, v, low in (("n_samples", n_samples, 8), ("n_aug", n_aug, 0),
                             ("encoding", encoding, 1), ("hidden", hidden, 1),
                             ("layers", layers, 1)):
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"{name} = {v!r} is outside the allowed range: integer >= {low}")
        channels = tuple(int(c) for c in options.pop("channels", (16, 32, 32)))
        kernel = int(options.pop("kernel", 5))
        width = int(options.pop("width", 128))
        af_width = int(options.pop("af_width", 128))
        z_length = float(options.pop("z_length", 0.1 * 4.35e-2 / 1.22e-3))
        seed = options.pop("seed", 0)
        time_features = int(options.pop("time_features", 0))
        time_series = options.pop("time_series", 0)
        harmonics = options.pop("pressure_harmonics", None)
        harmonics = (n_samples - 1) // 2 if harmonics is None else harmonics
        conditioning = options.pop("pressure_conditioning", 0)
        n_signals = options.pop("n_signals", 1)
        if options:
            raise ValueError(f"unknown SPINN option(s) {sorted(options)}; allowed: channels, "
                             "kernel, width, af_width, z_length, seed, time_features, "
                             "pressure_harmonics, pressure_conditioning, time_series, "
                             "n_signals")
        if isinstance(n_signals, bool) or not isinstance(n_signals, int) or n_signals < 1:
            raise ValueError(f"n_signals = {n_signals!r} is outside the allowed range: "
                             "integer >= 1")
        if isinstance(time_series, bool) or not isinstance(time_series, int) or time_series < 0:
            raise ValueError(f"time_series = {time_series!r} is outside the allowed range: "
                             "integer >= 0")
        if time_series and time_features:
            raise ValueError("time_series and time_features exclude each other; set one to 0")
        if time_features < 0:
            raise ValueError(f"time_features = {time_features} is outside the allowed range "
                             ">= 0")
        if isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1:
            raise ValueError(f"pressure_harmonics = {harmonics!r} is outside the allowed "
                             "range: integer >= 1")
        if isinstance(conditioning, bool) or not isinstance(conditioning, int) \
                or not 0 <= conditioning <= harmonics:
            raise ValueError(f"pressure_conditioning = {conditioning!r} is outside the allowed "
                             f"range: integer 0-{harmonics} (pressure_harmonics)")
        if not (len(channels) >= 1 and min(channels) >= 1 and kernel >= 1 and kernel % 2 == 1):
            raise ValueError(f"channels = {channels}, kernel = {kernel}; allowed: positive "
                             "channels, odd kernel")
        if not z_length > 0:
            raise ValueError(f"z_length = {z_length} is outside the allowed range (0, inf)")
        self.options = {"channels": list(channels), "kernel": kernel, "width": width,
                        "af_width": af_width, "z_length": z_length, "seed": seed,
                        "time_features": time_features, "pressure_harmonics": harmonics,
                        "pressure_conditioning": conditioning, "time_series": time_series,
                        "hidden": hidden, "layers": layers, "n_signals": n_signals}
        self.n_samples, self.n_aug, self.encoding = n_samples, n_aug, encoding
        self.z_length = z_length
        self.code_size = encoding + n_aug
        self.time_features = time_features
        self.time_series = time_series
        self.harmonics = harmonics
        self.conditioning = conditioning
        n_cond = 2 * conditioning + 1 if conditioning else 0
        n_time = 2 * time_features if time_features else (0 if time_series else 1)
        n_out = 3 * (2 * time_series + 1) if time_series else 3
        gen_state = torch.random.get_rng_state()
        torch.manual_seed(int(seed))
        self.n_signals = n_signals
        self.encoder = Encoder(n_samples, n_aug, encoding, channels, kernel, width, n_signals)
        self.decoder = Decoder(self.encoder, encoding, channels, kernel, width, n_signals)
        self.af = _mlp([encoding, af_width, af_width, af_width, n_samples], nn.ReLU)
        self.pinn = _mlp([2 + n_time + self.code_size + n_cond] + [hidden] * layers + [n_out],
                         nn.Tanh)
        self.pressure = _mlp([self.code_size] + [af_width] * 3 + [2 * harmonics + 1], nn.ReLU)
        torch.random.set_rng_state(gen_state)
        # fixed affine maps (set by spinn.train from the data; saved in the state dict)
        self.register_buffer("out_shift", torch.zeros(4))      # non-dimensional p_0, u_z, u_r, G
        self.register_buffer("out_scale", torch.ones(4))
        self.register_buffer("bp_affine", torch.tensor([0.0, 1.0]))  # p_nd -> normalised BP
        self.register_buffer("code_shift", torch.zeros(self.code_size))  # tag standardisation
        self.register_buffer("code_scale", torch.ones(self.code_size))

    # -- signal encoder component --------------------------------------------------------
    def encode(self, resistance, aug):
        """Normalised signal (B, L), or (B, C, L) for C channels, and augmented inputs (B, k)
        -> tag [R^E, y] (B, M+k)."""
        return torch.cat([self.encoder(resistance, aug), aug], dim=1)

    def reconstruct(self, code):
        """Tag (B, M+k) -> reconstructed normalised signal (B, L), or (B, C, L) (decoder)."""
        return self.decoder(code[:, :self.encoding])

    def af_bp(self, code):
        """Tag -> normalised BP (B, L) from the adaptive-filter network (phase 1)."""
        return self.af(code[:, :self.encoding])

    def bp(self, code, head: str = "pinn"):
        """Tag -> normalised BP (B, L): the sPINN's inlet pressure p_0 at the beat's L sample
        times (``head="pinn"``), or the AF network's prediction (``head="af"``)."""
        if head == "af":
            return self.af_bp(code)
        if head != "pinn":
            raise ValueError(f"head = {head!r} is not one of 'pinn', 'af'")
        return self.bp_affine[0] + self.bp_affine[1] * self.inlet_pressure(code)

    def inlet_pressure(self, code):
        """Tags (B, M+k) -> non-dimensional inlet pressure p_0 (B, L) at the L sample times
        t_j = 2 pi j / L (equal to `fields` at z = 0, any r)."""
        n = self.n_samples
        t = (2 * math.pi / n) * torch.arange(n, dtype=code.dtype, device=code.device)
        coef = self.pressure((code - self.code_shift) / self.code_scale)
        return self.out_shift[0] + self.out_scale[0] * coef @ self._basis(t).T

    def _basis(self, t, harmonics: int | None = None):
        """(N, 2K+1): 1, cos(k t) / k, sin(k t) / k, k = 1..K (K = ``harmonics``, default
        the pressure series'), so that unit coefficients give an O(1) beat and an O(1)
        time derivative."""
        k = torch.arange(1, (harmonics or self.harmonics) + 1, dtype=t.dtype, device=t.device)
        kt = t[:, None] * k[None, :]
        return torch.cat([torch.ones_like(t)[:, None], torch.cos(kt) / k, torch.sin(kt) / k],
                         dim=1)

    @torch.no_grad()
    def pressure_from_af(self) -> None:
        """Set the pressure head so that the inlet pressure equals the AF network's BP beat,
        projected on the series (exact but for the Nyquist component of an even-length
        beat), under the current tag standardisation and output scales.  The two networks
        have the same layers; the first absorbs the standardisation (the y entries get zero
        weight), the last maps samples to series coefficients by least squares.  spinn.train
        calls it at the start of phase 2: the sPINN starts from the BP that phase 1 learnt."""
        lin_af = [m for m in self.af if isinstance(m, nn.Linear)]
        lin_p = [m for m in self.pressure if isinstance(m, nn.Linear)]
        if [m.out_features for m in lin_af[:-1]] != [m.out_features for m in lin_p[:-1]]:
            raise ValueError("the AF network and the pressure head differ in width")
        m_ = self.encoding
        shift, scale = self.code_shift[:m_], self.code_scale[:m_]
        lin_p[0].weight.zero_()
        lin_p[0].weight[:, :m_] = lin_af[0].weight * scale
        lin_p[0].bias.copy_(lin_af[0].bias + lin_af[0].weight @ shift)
        for a, b in zip(lin_af[1:-1], lin_p[1:-1]):
            b.weight.copy_(a.weight)
            b.bias.copy_(a.bias)
        n = self.n_samples
        t = (2 * math.pi / n) * torch.arange(n, dtype=self.code_shift.dtype,
                                             device=self.code_shift.device)
        pinv = torch.linalg.pinv(self._basis(t))                     # (2K+1, L)
        y0, y1 = self.bp_affine
        s0, m0 = self.out_scale[0], self.out_shift[0]
        w, bias = lin_af[-1].weight, lin_af[-1].bias                 # (L, width), (L,)
        lin_p[-1].weight.copy_(pinv @ w / (y1 * s0))
        lin_p[-1].bias.copy_(pinv @ ((bias - y0) / (y1 * s0) - m0 / s0))

    # -- sPINN component -----------------------------------------------------------------
    def fields(self, r, z, t, code, beat=None):
        """Non-dimensional (r, z, t) (N,) each and tags -> p, u_z, u_r (N,) each.

        ``code``: the tag of every point (N, M+k), or with ``beat`` (N,) integer indices the
        tags of the beats (B, M+k) and the beat of every point: the pressure head and the
        tag's share of the first layer then run once per beat, not once per point (the same
        function; training passes beats)."""
        xz = [2 * r - 1, 2 * z / self.z_length - 1]
        if self.time_series:
            x = torch.stack(xz, dim=1)
        elif self.time_features:
            k = torch.arange(1, self.time_features + 1, dtype=t.dtype, device=t.device)
            kt = t[:, None] * k[None, :]
            x = torch.cat([torch.stack(xz, dim=1), torch.sin(kt), torch.cos(kt)], dim=1)
        else:
            x = torch.stack([*xz, t / math.pi - 1], dim=1)
        code = (code - self.code_shift) / self.code_scale
        coef = self.pressure(code)
        tag = [code]
        if self.conditioning:
            k, c = self.harmonics, self.conditioning
            tag.append(torch.cat([coef[:, :c + 1], coef[:, k + 1:k + 1 + c]], dim=1).detach())
        first = self.pinn[0]
        n_x = x.shape[1]
        h_tag = torch.nn.functional.linear(torch.cat(tag, dim=1), first.weight[:, n_x:],
                                           first.bias)
        if beat is not None:
            h_tag, coef = h_tag[beat], coef[beat]
        o = self.pinn[1:](x @ first.weight[:, :n_x].T + h_tag)
        if self.time_series:
            basis = self._basis(t, self.time_series)
            o = (o.view(-1, 3, basis.shape[1]) * basis[:, None, :]).sum(dim=2)
        o = o * self.out_scale[1:] + self.out_shift[1:]
        p0 = (coef * self._basis(t)).sum(dim=1)
        return self.out_shift[0] + self.out_scale[0] * p0 + z * o[:, 2], o[:, 0], o[:, 1]

    def forward(self, r, z, t, resistance, aug):
        """The combined model f(x_k) of 7.3.2: points and beats -> p, u_z, u_r."""
        return self.fields(r, z, t, self.encode(resistance, aug))

    def sizes(self) -> dict:
        """Constructor arguments and parameter counts (saved in model.json)."""
        count = lambda m: sum(p.numel() for p in m.parameters())     # noqa: E731
        return {"n_samples": self.n_samples, "n_aug": self.n_aug, "encoding": self.encoding,
                "code_size": self.code_size, "options": dict(self.options),
                "parameters": {k: count(getattr(self, k)) for k in
                               ("encoder", "decoder", "af", "pinn", "pressure")}}
