within PDO.Functions;
function sincosTurns "cos(2 pi t) and sin(2 pi t) of a phase t in turns, IEEE operations only"
  input Real t(min = 0, unit = "1") "Phase in turns, t >= 0";
  output Real cs[2](each unit = "1") "{cos(2 pi t), sin(2 pi t)}";
protected
  constant Real SIN[10](each unit = "1") = {6.283185307179586, -41.34170224039976,
    81.60524927607506, -76.70585975306139, 42.058693944897655, -15.09464257682299,
    3.819952584848282, -0.7181223017785006, 0.10422916220813984, -0.012031585942120627}
    "Taylor coefficients of sin(2 pi w)/w in w^2 (pdo_fmu.core.readout._SIN)";
  constant Real COS[10](each unit = "1") = {1.0, -19.739208802178716, 64.9393940226683,
    -85.45681720669373, 60.24464137187666, -26.4262567833744, 7.903536371318469,
    -1.714390711088672, 0.28200596845579123, -0.03638284114254567}
    "Taylor coefficients of cos(2 pi w) in w^2 (pdo_fmu.core.readout._COS)";
  Real r(unit = "1") "t - floor(t)";
  Real q(unit = "1") "Quadrant floor(4 r)";
  Real w(unit = "1") "r - q/4, or its complement 1/4 - (r - q/4) when above 1/8";
  Real w2(unit = "1") "w^2";
  Real s(unit = "1") "sin(2 pi w)";
  Real c(unit = "1") "cos(2 pi w)";
  Real tmp(unit = "1") "For the swap";
algorithm
  tmp := 0.0;
  r := t - floor(t);
  q := floor(4.0*r);
  w := r - 0.25*q;
  if w > 0.125 then
    w := 0.25 - w;
  end if;
  w2 := w*w;
  s := SIN[10];
  c := COS[10];
  for k in 1:9 loop
    s := s*w2 + SIN[10 - k];
    c := c*w2 + COS[10 - k];
  end for;
  s := w*s;
  if r - 0.25*q > 0.125 then
    tmp := s;
    s := c;
    c := tmp;
  end if;
  if q == 0 then
    cs := {c, s};
  elseif q == 1 then
    cs := {-s, c};
  elseif q == 2 then
    cs := {-c, -s};
  else
    cs := {s, -c};
  end if;
  annotation (Documentation(info="<html>
<p>The sine and cosine of the demodulation of the eq. (10) bits in the
<a href=\"modelica://PDO.FrequencyCounter\">FrequencyCounter</a>: the same operations as
pdo_fmu.core.readout.sincos_turns (docs/sensor.md, &quot;The estimators&quot;), so that the
block gives readout's numbers. The turn is reduced exactly: r = t &minus; floor(t), the
quadrant q = floor(4r), w = r &minus; q/4, for w &gt; 1/8 the complement 1/4 &minus; w with sine
and cosine swapped; the Taylor polynomials (readout's coefficients, in Horner form in
w<sup>2</sup>) then run on |2&pi;w| &le; &pi;/4, and the result is rotated by q quarter turns.
Dimensionless.</p>
</html>"));
end sincosTurns;
