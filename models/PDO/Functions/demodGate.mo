within PDO.Functions;
function demodGate "The demodulating estimate of one gate of bits and the state for the next"
  input Integer b[:] "The gate's N bits (+1 or -1) in sample order, N >= 4";
  input Real fRef(unit = "1") "Carried state: the reference frequency (0 before acquisition)";
  input Real phase(unit = "1") "Carried state: the previous gate's phase in turns";
  input Integer gates "Carried state: gates since acquisition (0: this gate acquires)";
  output Real r[5](each unit = "1")
    "{f (cycles per sample), valid (1 or 0), fRef, phase, gates} (the state for the next gate)";
protected
  constant Real MARGIN(unit = "1") = 0.25
    "Largest |f - fRef| N of a valid gate (pdo_fmu.core.readout._MARGIN)";
  Integer n = size(b, 1) "Gate length N";
  Integer h = div(size(b, 1), 2) "Half the gate";
  Integer changes "Sign changes within the gate (N - 1 pairs)";
  Real f0(unit = "1") "The count's frequency";
  Real fr(unit = "1") "The reference frequency";
  Real X[2](each unit = "1") "The gate's phasor";
  Real X1[2](each unit = "1") "The first half's phasor";
  Real X2[2](each unit = "1") "The second half's phasor";
  Real ph(unit = "1") "The gate's phase in turns";
  Real d(unit = "1") "Phase advance less the reference's, in turns";
  Real offset(unit = "1") "f - fRef";
algorithm
  // every variable defined before the branches (rumoca 0.10.2 requires it)
  changes := 0;
  f0 := 0.0;
  fr := 0.0;
  X := {0.0, 0.0};
  X1 := {0.0, 0.0};
  X2 := {0.0, 0.0};
  ph := 0.0;
  d := 0.0;
  offset := 0.0;
  for j in 2:n loop
    if b[j] <> b[j - 1] then
      changes := changes + 1;
    end if;
  end for;
  if changes == 0 then
    // no sign change, in either state: constant bits' phasor is not 0 unless fRef N is an
    // integer, so the phase advance alone would read round(fRef N)/N
    r := {0.0, 0.0, 0.0, 0.0, 0.0};
  elseif gates == 0 then
    // acquisition: the count of the gate (N - 1 pairs), refined by its two halves
    f0 := changes/(2.0*(n - 1));
    X1 := gatePhasor(b, f0, 0, h - 1);
    X2 := gatePhasor(b, f0, h, 2*h - 1);
    fr := f0 + phaseTurns(X2[2]*X1[1] - X2[1]*X1[2], X2[1]*X1[1] + X2[2]*X1[2])/h;
    X := gatePhasor(b, fr, 0, n - 1);
    if X[1] == 0 and X[2] == 0 then
      r := {0.0, 0.0, 0.0, 0.0, 0.0};
    else
      r := {fr, 1.0, fr, phaseTurns(X[2], X[1]), 1.0};
    end if;
  else
    X := gatePhasor(b, fRef, 0, n - 1);
    if X[1] == 0 and X[2] == 0 then
      r := {fRef, 0.0, 0.0, 0.0, 0.0};
    else
      ph := phaseTurns(X[2], X[1]);
      d := ph - phase - fRef*n;
      offset := (d - floor(d + 0.5))/n;
      if abs(offset)*n > MARGIN then
        r := {fRef + offset, 0.0, 0.0, 0.0, 0.0};
      else
        r := {fRef + offset, 1.0, fRef, ph, gates + 1};
      end if;
    end if;
  end if;
  annotation (Documentation(info="<html>
<p>One gate of the demodulating estimator on the eq. (10) bits, the same operations as
pdo_fmu.core.readout.demod_gate (docs/sensor.md, &quot;The estimators&quot;). Acquisition
(<code>gates</code> = 0): f<sub>ref</sub> = the gate's count c/(2(N&minus;1)) refined by the
phase advance between its two halves of h = N div 2 bits (split_frequency), the phase &phi; =
arg X/(2&pi;) of the gate's phasor X at f<sub>ref</sub> carried. After: f = f<sub>ref</sub> +
wrap(&phi; &minus; &phi;<sub>prev</sub> &minus; f<sub>ref</sub>N)/N, wrap(t) = t &minus;
floor(t + 1/2). Invalid (and back to acquisition) when the gate has no sign change (constant
bits, a latched loop: checked first, in either state), no fundamental (X = 0) or |f &minus;
f<sub>ref</sub>|N &gt; 1/4 (out of the capture range); f is then 0 without a sign change or at
acquisition, f<sub>ref</sub> for X = 0 after it and f<sub>ref</sub> + offset out of range, as
readout's. One array output (rumoca 0.10.2 does not take a call with several outputs
inside <code>when</code>). Dimensionless.</p>
</html>"));
end demodGate;
