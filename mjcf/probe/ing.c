#include "common.h"
int main(){load("mjcf/pick_place.xml");set_from_key("neutral");int OQ=M->jnt_qposadr[jid("object_free")],OS=sid("object");
 double*q=D->qpos+OQ;mju_copy3(q,D->site_xpos+3*EE);q[3]=1;q[4]=q[5]=q[6]=0;D->qpos[LF]=D->qpos[RF]=0.0175;D->ctrl[ACT_GRIP]=0;mj_forward(M,D);
 double p0[3];mju_copy3(p0,D->site_xpos+3*OS);
 for(int t=0;t<24;t++)act(0);double p1[3];mju_copy3(p1,D->site_xpos+3*OS);for(int t=0;t<72;t++)act(0);
 printf("object in gripper: after 1 s moved %.2f mm, 3 more s %.2f mm; fingers %.4f %.4f; obj z %.4f\nqpos:",dist3(p0,p1)*1000,dist3(p1,D->site_xpos+3*OS)*1000,D->qpos[LF],D->qpos[RF],D->site_xpos[3*OS+2]);
 for(int i=0;i<M->nq;i++)printf(" %.4f",D->qpos[i]);printf("\n");
 // then carry to tray & drop to check
 const double*tc=D->site_xpos+3*sid("tray_center");double R[9];topdown(0,R);double pt[3]={tc[0],tc[1],0.12};moveto(pt,R,0,40,0.02);moveto(pt,R,0.037,30,0.02);
 printf("carried to tray and dropped: obj %.3f %.3f %.3f (tray centre %.3f %.3f)\n",D->site_xpos[3*OS],D->site_xpos[3*OS+1],D->site_xpos[3*OS+2],tc[0],tc[1]);}
