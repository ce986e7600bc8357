within PDO.Functions;
function phaseTurns "atan2(y, x)/(2 pi) in turns, IEEE operations only; 0 for x = y = 0"
  input Real y(unit = "1") "Imaginary part";
  input Real x(unit = "1") "Real part";
  output Real a(unit = "1") "The phase in turns, -1/2 ... 1/2";
protected
  constant Real ATAN[12](each unit = "1") = {1.0, -0.3333333333333333, 0.2,
    -0.14285714285714285, 0.1111111111111111, -0.09090909090909091, 0.07692307692307693,
    -0.06666666666666667, 0.058823529411764705, -0.05263157894736842, 0.047619047619047616,
    -0.043478260869565216}
    "Series of atan(z)/z in z^2, (-1)^k/(2k+1) (pdo_fmu.core.readout._ATAN)";
  constant Real TWO_OVER_PI(unit = "1") = 0.6366197723675814
    "4 atan(z) in radians to turns: 4/(2 pi) (pdo_fmu.core.readout._TWO_OVER_PI)";
  Real z(unit = "1") "min(|x|, |y|)/max(|x|, |y|), then halved twice";
  Real z2(unit = "1") "z^2";
  Real p(unit = "1") "The series";
algorithm
  // every variable defined before the branches (rumoca 0.10.2 requires it)
  z := 0.0;
  z2 := 0.0;
  p := 0.0;
  a := 0.0;
  if not (x == 0 and y == 0) then
    z := if abs(y) > abs(x) then abs(x)/abs(y) else abs(y)/abs(x);
    for k in 1:2 loop
      z := z/(1.0 + sqrt(1.0 + z*z));
    end for;
    z2 := z*z;
    p := ATAN[12];
    for k in 1:11 loop
      p := p*z2 + ATAN[12 - k];
    end for;
    a := (z*p)*TWO_OVER_PI;
    if abs(y) > abs(x) then
      a := 0.25 - a;
    end if;
    if x < 0 then
      a := 0.5 - a;
    end if;
    if y < 0 then
      a := -a;
    end if;
  end if;
  annotation (Documentation(info="<html>
<p>The phase of the demodulation of the eq. (10) bits in the
<a href=\"modelica://PDO.FrequencyCounter\">FrequencyCounter</a>: the same operations as
pdo_fmu.core.readout.phase_turns (docs/sensor.md, &quot;The estimators&quot;). The ratio
z = |y|/|x| or its inverse (&le; 1) is halved twice with atan z = 2 atan(z/(1 +
&radic;(1 + z<sup>2</sup>))) to &le; tan(&pi;/16), where the series (readout's coefficients,
Horner form in z<sup>2</sup>) converges; the octant and the quadrant are then restored
exactly. Dimensionless.</p>
</html>"));
end phaseTurns;
