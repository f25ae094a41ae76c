// mult18_reg: a signed 18 x 18 multiply with its operands and its product in registers, the
// shape of one ECP5 MULT18X18D with its own input registers (A, B) and output register on.
//
//   edge with operand_en_i: a_q, b_q <= a_i, b_i
//   edge with product_en_i: p_o <= a_q * b_q (exact, 36 bits signed)
//
// The enables change no result a user reads (each user loads the product only in the clock
// after its operands); they keep the registers still on idle clocks, which a simulator then
// need not compute, and they are the DSP's clock enables CE0 (operands) and CE1 (product).
//
// Why the DSP's own registers: Yosys' synth_ecp5 maps a multiply to a MULT18X18D with every
// register off and leaves the registers around it in fabric, so each product is a fabric
// register -> route -> multiplier -> route -> fabric register path: 3.9 ns inside the
// multiplier and, where the placer puts the registers far away, 5-6 ns of route (the worst
// paths of hil_top before this block existed, docs/fpga_timing.md). With the registers inside
// the DSP, the multiply is register to register within the block, and the routes at its two
// ends each have a clock to themselves.
//
// AMB_ECP5_DSP (defined by the FPGA flow, scripts/fpga_timing.py, for synth_ecp5 only) selects
// the primitive; every other reader (Verilator, Icarus, Yosys' xc2vp estimate) gets the
// behavioural model below, which is the definition of what the primitive computes here.
module mult18_reg (
  input  logic               clk_i,
  input  logic               operand_en_i,  // load a_i, b_i at this edge
  input  logic               product_en_i,  // load the product of the held operands
  input  logic signed [17:0] a_i,
  input  logic signed [17:0] b_i,
  output logic signed [35:0] p_o
);

`ifdef AMB_ECP5_DSP
  MULT18X18D #(
    .REG_INPUTA_CLK   ("CLK0"),
    .REG_INPUTA_CE    ("CE0"),
    .REG_INPUTA_RST   ("RST0"),
    .REG_INPUTB_CLK   ("CLK0"),
    .REG_INPUTB_CE    ("CE0"),
    .REG_INPUTB_RST   ("RST0"),
    .REG_OUTPUT_CLK   ("CLK0"),
    .REG_OUTPUT_CE    ("CE1"),
    .REG_OUTPUT_RST   ("RST0"),
    .REG_PIPELINE_CLK ("NONE"),
    .REG_INPUTC_CLK   ("NONE"),
    .GSR              ("DISABLED"),
    .RESETMODE        ("SYNC"),
    .SOURCEB_MODE     ("B_SHIFT"),
    .MULT_BYPASS      ("DISABLED")
  ) u_dsp (
    .A17(a_i[17]), .A16(a_i[16]), .A15(a_i[15]), .A14(a_i[14]), .A13(a_i[13]), .A12(a_i[12]),
    .A11(a_i[11]), .A10(a_i[10]), .A9(a_i[9]), .A8(a_i[8]), .A7(a_i[7]), .A6(a_i[6]), .A5(a_i[5]),
    .A4(a_i[4]), .A3(a_i[3]), .A2(a_i[2]), .A1(a_i[1]), .A0(a_i[0]),
    .B17(b_i[17]), .B16(b_i[16]), .B15(b_i[15]), .B14(b_i[14]), .B13(b_i[13]), .B12(b_i[12]),
    .B11(b_i[11]), .B10(b_i[10]), .B9(b_i[9]), .B8(b_i[8]), .B7(b_i[7]), .B6(b_i[6]), .B5(b_i[5]),
    .B4(b_i[4]), .B3(b_i[3]), .B2(b_i[2]), .B1(b_i[1]), .B0(b_i[0]),
    .C17(1'b0), .C16(1'b0), .C15(1'b0), .C14(1'b0), .C13(1'b0), .C12(1'b0), .C11(1'b0), .C10(1'b0),
    .C9(1'b0), .C8(1'b0), .C7(1'b0), .C6(1'b0), .C5(1'b0), .C4(1'b0), .C3(1'b0), .C2(1'b0),
    .C1(1'b0), .C0(1'b0),
    .SIGNEDA(1'b1), .SIGNEDB(1'b1), .SOURCEA(1'b0), .SOURCEB(1'b0),
    .CLK0(clk_i), .CE0(operand_en_i), .CE1(product_en_i), .RST0(1'b0),
    .P35(p_o[35]), .P34(p_o[34]), .P33(p_o[33]), .P32(p_o[32]), .P31(p_o[31]), .P30(p_o[30]),
    .P29(p_o[29]), .P28(p_o[28]), .P27(p_o[27]), .P26(p_o[26]), .P25(p_o[25]), .P24(p_o[24]),
    .P23(p_o[23]), .P22(p_o[22]), .P21(p_o[21]), .P20(p_o[20]), .P19(p_o[19]), .P18(p_o[18]),
    .P17(p_o[17]), .P16(p_o[16]), .P15(p_o[15]), .P14(p_o[14]), .P13(p_o[13]), .P12(p_o[12]),
    .P11(p_o[11]), .P10(p_o[10]), .P9(p_o[9]), .P8(p_o[8]), .P7(p_o[7]), .P6(p_o[6]), .P5(p_o[5]),
    .P4(p_o[4]), .P3(p_o[3]), .P2(p_o[2]), .P1(p_o[1]), .P0(p_o[0])
  );
`else
  logic signed [17:0] a_q, b_q;

  always_ff @(posedge clk_i) begin
    if (operand_en_i) begin
      a_q <= a_i;
      b_q <= b_i;
    end
    if (product_en_i) p_o <= a_q * b_q;
  end
`endif

endmodule
