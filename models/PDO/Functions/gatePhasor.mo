within PDO.Functions;
function gatePhasor "DFT of bits at a reference frequency over the indices j = first ... last"
  input Integer b[:] "Bits of the gate (+1 or -1) in sample order, b[1] at index j = 0";
  input Real fRef(unit = "1") "Reference frequency, cycles per sample";
  input Integer first "First index j (0-based)";
  input Integer last "Last index j (0-based, at most size(b, 1) - 1)";
  output Real X[2](each unit = "1") "{re, im} of sum of b_j exp(-2 pi i fRef j), in index order";
protected
  Real cs[2](each unit = "1") "{cos, sin}(2 pi fRef j)";
algorithm
  X := {0.0, 0.0};
  for j in first:last loop
    cs := sincosTurns(fRef*j);
    X := {X[1] + b[j + 1]*cs[1], X[2] + (-(b[j + 1]*cs[2]))};
  end for;
  annotation (Documentation(info="<html>
<p>The fundamental of the eq. (10) bits over part of a gate, as
pdo_fmu.core.readout.gate_phasor and split_frequency compute it: the reference phase
f<sub>ref</sub>&middot;j rounded once (a product), then
<a href=\"modelica://PDO.Functions.sincosTurns\">sincosTurns</a>, the sums in index order.
Dimensionless.</p>
</html>"));
end gatePhasor;
